//! The construction of [`Mode`]s from eigenpairs: normalization, conjugate
//! twins, residuals, and the per-thread lists of dropped modes.

use faer::c64;
use nalgebra::DMatrix;

use super::shape::{displacements_of_rows, vector_rows};
use super::{Mode, ModeOptions, Modes, sort_modes};
use crate::eigen::residual_with_norm;
use crate::model::ModelInfo;
use crate::pool;

thread_local! {
    /// Emptied lists of modes of dropped modes ([`recycle`]).
    static SPARE_MODES: std::cell::RefCell<Vec<Vec<Mode>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Most lists of modes [`recycle`] keeps per thread.
const MAX_SPARE_MODE_LISTS: usize = 16;

/// An empty list of modes, with the capacity of a recycled one when there
/// is one ([`recycle`]).
fn spare_modes() -> Vec<Mode> {
    crate::with_scratch(&SPARE_MODES, |s| s.pop()).unwrap_or_default()
}

/// Drop `modes`, keeping the buffers of its vectors and displacements for
/// [`pool::spare_buffer`]: a sweep builds the same number of them at every
/// point, so it then allocates almost none (one list for both kinds: where
/// their lengths differ, a buffer may grow once when it changes kind).
pub(crate) fn recycle(modes: Modes) {
    let Modes {
        modes: mut list,
        mass,
        energy_whitening,
        ..
    } = modes;
    for m in list.drain(..) {
        pool::recycle_buffer(m.vector);
        pool::recycle_buffer(m.displacement);
    }
    pool::recycle_real(mass);
    pool::recycle_real(energy_whitening);
    crate::with_scratch(&SPARE_MODES, |s| {
        if s.len() < MAX_SPARE_MODE_LISTS && list.capacity() > 0 {
            s.push(list);
        }
    });
}

/// Whether `b` is exactly the entrywise conjugate of `a` (same length).
#[inline(always)]
pub(crate) fn is_conj_of(b: &[c64], a: &[c64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| *y == x.conj())
}

/// Scale to unit 2-norm and rotate the phase so the largest entry is real
/// and positive (the first of equal ones), making eigenvectors deterministic.
#[inline(always)]
pub(crate) fn normalize(v: &mut [c64]) {
    // (State vectors have even length 2h: known at compile time for h ≤ 8.)
    let len = v.len();
    if len % 2 == 0 {
        with_size!(len / 2, h => normalize_sized(crate::Times::<2, _>(h), v))
    } else {
        normalize_sized(len, v)
    }
}

/// [`normalize`] for `v` of length `len`.
#[inline(always)]
fn normalize_sized(len: impl crate::Size, v: &mut [c64]) {
    let v = &mut v[..len.get()];
    let norm: f64 = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
    if norm == 0.0 {
        return;
    }
    // |x| > |best| (1 + 1e-12), compared on squares (no hypot per entry).
    const TIE: f64 = (1.0 + 1e-12) * (1.0 + 1e-12);
    let mut best = 0;
    let mut best_sq = v[0].norm_sqr();
    for (i, x) in v.iter().enumerate() {
        let sq = x.norm_sqr();
        if sq > best_sq * TIE {
            best = i;
            best_sq = sq;
        }
    }
    // One factor `phase / norm` (conjugation-symmetric, so a conjugate
    // vector still normalizes to exactly the conjugate).
    let f = v[best].conj() / best_sq.sqrt() / norm;
    for x in v.iter_mut() {
        *x *= f;
    }
}

/// [`residual_with_norm`] of an interleaved state matrix ([`is_interleaved`]):
/// its rows `2j` give `v_{2j+1} − s v_{2j}` (the other terms of those rows
/// are exact zeros), so only the rows `2j + 1` are multiplied out. The same
/// sums in the same order: the same value.
#[inline(always)]
fn residual_interleaved(a: &DMatrix<f64>, an: f64, s: c64, v: &[c64]) -> f64 {
    with_size!(a.nrows() / 2, n => residual_interleaved_sized(n, a, an, s, v))
}

/// [`residual_interleaved`] for `n` coordinates.
#[inline(always)]
fn residual_interleaved_sized(
    n: impl crate::Size,
    a: &DMatrix<f64>,
    an: f64,
    s: c64,
    v: &[c64],
) -> f64 {
    let n = n.get();
    let n2 = 2 * n;
    let v = &v[..n2];
    if v.iter().any(|x| !(x.re.is_finite() && x.im.is_finite())) {
        return f64::INFINITY;
    }
    // Row by row (one accumulator each, summed over the columns in order).
    let a = &a.as_slice()[..n2 * n2];
    let mut num = 0.0;
    for j in 0..n {
        let mut o = -s * v[2 * j + 1];
        for (c, vc) in v.iter().enumerate() {
            o += vc * a[c * n2 + 2 * j + 1];
        }
        num += (-s * v[2 * j] + v[2 * j + 1]).norm_sqr();
        num += o.norm_sqr();
    }
    let vn: f64 = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
    if an == 0.0 || vn == 0.0 {
        return if num == 0.0 { 0.0 } else { f64::INFINITY };
    }
    num.sqrt() / (an * vn)
}

wide_fn! {
    /// [`build_modes_in`], for AVX2 where the CPU has it.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn build_modes(
        info: &ModelInfo,
        a: &DMatrix<f64>,
        interleaved: bool,
        report_jac: &[f64],
        spin_hz: f64,
        opts: &ModeOptions,
        vals: Vec<c64>,
        vecs: Vec<Vec<c64>>,
    ) -> (Vec<Mode>, f64, f64) => build_modes_in
}

/// Sorted modes, spectral radius and worst residual of eigenpairs of `a`
/// (`interleaved`: whether [`is_interleaved`] holds for `a`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_modes_in(
    info: &ModelInfo,
    a: &DMatrix<f64>,
    interleaved: bool,
    report_jac: &[f64],
    spin_hz: f64,
    opts: &ModeOptions,
    vals: Vec<c64>,
    vecs: Vec<Vec<c64>>,
) -> (Vec<Mode>, f64, f64) {
    let spectral_radius = vals.iter().map(|s| s.norm_sqr()).fold(0.0, f64::max).sqrt();
    let scale_hz = spectral_radius / std::f64::consts::TAU + spin_hz.abs();
    let mut worst = 0.0f64;
    let mut modes: Vec<Mode> = spare_modes();
    modes.reserve(vals.len());
    let a_norm = crate::frobenius(a.as_slice());
    let rows = vector_rows(info, report_jac);
    let mut vecs = vecs;
    // (Pairs beyond the shorter of the two are ignored, as a zip would.)
    let count = vals.len().min(vecs.len());
    // In passes over all eigenpairs, each of independent work (so the
    // eigenpairs' dependency chains overlap), the same operations as one
    // eigenpair at a time. First, which eigenpair is the conjugate twin of
    // the one before (checked on the vectors as given, before `normalize`):
    // a conjugate vector normalizes to the conjugate, so its vector is
    // that, and its residual and displacements (`R v̄`) are the same and
    // the conjugates.
    let mut twin: smallvec::SmallVec<[bool; 32]> = smallvec::smallvec![false; count];
    for i in 1..count {
        let s = vals[i - 1];
        twin[i] = s.im != 0.0 && vals[i] == s.conj() && is_conj_of(&vecs[i], &vecs[i - 1]);
    }
    for (v, _) in vecs[..count].iter_mut().zip(&twin).filter(|(_, t)| !**t) {
        normalize(v);
    }
    for i in 1..count {
        if twin[i] {
            let (head, tail) = vecs.split_at_mut(i);
            tail[0]
                .iter_mut()
                .zip(&head[i - 1])
                .for_each(|(y, x)| *y = x.conj());
        }
    }
    let mut residuals: smallvec::SmallVec<[f64; 32]> = smallvec::smallvec![0.0; count];
    for i in (0..count).filter(|&i| !twin[i]) {
        let (s, v) = (vals[i], &vecs[i]);
        residuals[i] = if interleaved {
            residual_interleaved(a, a_norm, s, v)
        } else {
            residual_with_norm(a, a_norm, s, v)
        };
    }
    let mut displacements: smallvec::SmallVec<[Vec<c64>; 32]> = smallvec::SmallVec::new();
    for i in 0..count {
        let d = if twin[i] {
            let mut d = pool::spare_buffer();
            d.extend(displacements[i - 1].iter().map(|x| x.conj()));
            residuals[i] = residuals[i - 1];
            d
        } else {
            displacements_of_rows(&rows, &vecs[i])
        };
        displacements.push(d);
    }
    for (i, (&s, displacement)) in vals[..count].iter().zip(displacements).enumerate() {
        let residual = residuals[i];
        worst = worst.max(if residual.is_nan() {
            f64::INFINITY
        } else {
            residual
        });
        let vector = std::mem::take(&mut vecs[i]);
        modes.push(Mode::of_pair(
            info,
            spin_hz,
            scale_hz,
            opts,
            s,
            vector,
            displacement,
            residual,
        ));
    }
    sort_modes(&mut modes);
    pool::recycle_buffer(vals);
    (modes, spectral_radius, worst)
}
