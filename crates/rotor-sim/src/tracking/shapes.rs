//! What tracking compares: the mode shapes of a point in the chosen metric,
//! and their MAC.

use faer::c64;

use super::{Anchor, TrackingMetric};
use crate::dense;
use crate::modes::{Modes, is_conj_of};

/// `a == b`, every entry compared without early exits (the common case
/// is equal).
fn same_values(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(true, |eq, (x, y)| eq & (x == y))
}

/// Modal assurance criterion `|uᴴv|² / (|u|²|v|²)` (0 for a zero vector).
pub fn mac(u: &[c64], v: &[c64]) -> f64 {
    mac_with(u, norm_sqr(u), v, norm_sqr(v))
}

/// `|u|²`, summed in the order [`mac`] sums it.
pub(super) fn norm_sqr(u: &[c64]) -> f64 {
    // (The same sum, with the length known at compile time when small.)
    with_size!(u.len(), len => norm_sqr_sized(len, u))
}

/// [`norm_sqr`] of the first `len` entries.
#[inline(always)]
fn norm_sqr_sized(len: impl crate::Size, u: &[c64]) -> f64 {
    let u = &u[..len.get()];
    u.iter().fold(0.0, |acc, a| acc + a.norm_sqr())
}

/// `uᴴ v` (over the shorter of the two), summed in order.
fn dot_conj(u: &[c64], v: &[c64]) -> c64 {
    let len = u.len().min(v.len());
    with_size!(len, len => dot_conj_sized(len, u, v))
}

/// [`dot_conj`] over the first `len` entries.
#[inline(always)]
fn dot_conj_sized(len: impl crate::Size, u: &[c64], v: &[c64]) -> c64 {
    let len = len.get();
    let (u, v) = (&u[..len], &v[..len]);
    let mut dot = c64::new(0.0, 0.0);
    for (a, b) in u.iter().zip(v) {
        dot += a.conj() * b;
    }
    dot
}

/// [`mac`] with the squared norms `nu = |u|²`, `nv = |v|²` given (tracking
/// compares every vector with every other, so it computes them once).
pub(super) fn mac_with(u: &[c64], nu: f64, v: &[c64], nv: f64) -> f64 {
    if nu == 0.0 || nv == 0.0 {
        return 0.0;
    }
    dot_conj(u, v).norm_sqr() / (nu * nv)
}

/// The MAC of the tracking vectors `(t, σ t)` and `(t', σ' t')`, from the
/// MAC of `t` and `t'` and the rates `σ = s/ρ`: `(t, σt)ᴴ(t', σ't') =
/// (1 + σ̄σ') tᴴt'`, so the rate part only rescales the shape MAC by
/// `|1 + σ̄σ'|² / ((1 + |σ|²)(1 + |σ'|²))`.
pub(super) fn mac_with_rate(shape_mac: f64, sigma: c64, sigma2: c64) -> f64 {
    let f = (c64::new(1.0, 0.0) + sigma.conj() * sigma2).norm_sqr()
        / ((1.0 + sigma.norm_sqr()) * (1.0 + sigma2.norm_sqr()));
    shape_mac * f
}

/// `W p`: a displacement `p` (length `k`) through the row-major `n × k`
/// whitening `w` (see [`Modes::energy_whitening`]), appended to `out`.
fn whiten(w: &[f64], k: usize, p: &[c64], out: &mut Vec<c64>) {
    // (k is 3 per vector report: known at compile time for up to 8 of them.)
    if k % 3 == 0 {
        with_size!(k / 3, r => whiten_sized(crate::Times::<3, _>(r), w, p, out))
    } else {
        whiten_sized(k, w, p, out)
    }
}

/// [`whiten`] for `p` of length `k`.
#[inline(always)]
fn whiten_sized(k: impl crate::Size, w: &[f64], p: &[c64], out: &mut Vec<c64>) {
    let k = k.get();
    let p = &p[..k];
    for row in w.chunks_exact(k) {
        let (mut re, mut im) = (0.0, 0.0);
        for (wij, pj) in row[..k].iter().zip(p) {
            re += wij * pj.re;
            im += wij * pj.im;
        }
        out.push(c64::new(re, im));
    }
}

/// The mode shapes that tracking compares at one point (see the module docs).
#[derive(Default)]
pub(super) struct Shapes {
    /// Per mode, the shape `t` in this point's metric (flat, `dim` each).
    pub(super) t: Vec<c64>,
    /// `|t|²` per mode.
    pub(super) tn: Vec<f64>,
    pub(super) dim: usize,
    /// The energy whitening was used: the previous point's modes must be
    /// compared through this point's `W` applied to their displacements.
    energy: bool,
}

/// The shapes `t` of every mode of a point in `metric`.
/// `spare` lends its buffers (the shapes of an earlier point).
pub(super) fn shapes(pt: &Modes, metric: TrackingMetric, spare: Shapes) -> Shapes {
    let n = pt.modes.first().map_or(0, |m| m.vector.len() / 2);
    let k = pt.modes.first().map_or(0, |m| m.displacement.len());
    let w = &pt.energy_whitening;
    let energy = matches!(metric, TrackingMetric::Auto | TrackingMetric::Energy)
        && k > 0
        && w.len() == n * k;
    let (mut t, mut tn) = (spare.t, spare.tn);
    t.clear();
    tn.clear();
    t.reserve(pt.modes.len() * n.max(k));
    // Only the mass metric needs the Cholesky factor of M.
    let chol = (!energy
        && matches!(
            metric,
            TrackingMetric::Auto | TrackingMetric::Energy | TrackingMetric::Mass
        ))
    .then(|| {
        let mut l = Vec::new();
        dense::cholesky_symmetrized(n, &pt.mass, &mut l).then_some(l)
    })
    .flatten();
    for (j, md) in pt.modes.iter().enumerate() {
        let q = md.vector.iter().step_by(2);
        if energy {
            // The conjugate twin of an earlier mode: `W p̄` is exactly the
            // conjugate of `W p` (W is real).
            let twin = (md.s.im != 0.0)
                .then(|| {
                    pt.modes[..j].iter().position(|e| {
                        e.s == md.s.conj()
                            && e.displacement.len() == k
                            && is_conj_of(&md.displacement, &e.displacement)
                    })
                })
                .flatten();
            match twin {
                Some(i) => {
                    // (Every earlier shape is `W p`, of length n.)
                    let at = t.len();
                    t.extend_from_within(i * n..(i + 1) * n);
                    t[at..].iter_mut().for_each(|x| *x = x.conj());
                }
                None => whiten(w, k, &md.displacement, &mut t),
            }
        } else if metric == TrackingMetric::Reports {
            t.extend_from_slice(&md.displacement);
        } else if let Some(l) = &chol {
            // (Lᵀ q)_j = Σ_{i ≥ j} L_ij q_i
            let qv: Vec<c64> = q.cloned().collect();
            t.extend((0..n).map(|j| (j..n).map(|i| qv[i] * l[i * n + j]).sum::<c64>()));
        } else {
            t.extend(q.cloned());
        }
    }
    let m = pt.modes.len();
    let dim = t.len().checked_div(m).unwrap_or(0);
    tn.extend(t.chunks(dim.max(1)).map(norm_sqr));
    Shapes { t, tn, dim, energy }
}

/// `s / ρ` (0 when `ρ` is not positive): the rate part of a tracking vector.
pub(super) fn rate(s: c64, rho: f64) -> c64 {
    if rho > 0.0 {
        s / rho
    } else {
        c64::new(0.0, 0.0)
    }
}

/// The anchor's shapes as the current point compares them: its own, when
/// they are in the current point's metric, else its displacements mapped
/// into it (zeros where there is no common metric).
pub(super) enum Previous<'a> {
    Own {
        shapes: &'a Shapes,
        order: &'a [usize],
    },
    Mapped {
        t: &'a [c64],
        dim: usize,
    },
}

impl Previous<'_> {
    /// Column `i`'s previous shape and its `|t|²`.
    pub(super) fn shape(&self, i: usize) -> (&[c64], f64) {
        match self {
            Previous::Own { shapes, order } => {
                let (o, dim) = (order[i], shapes.dim);
                (&shapes.t[o * dim..(o + 1) * dim], shapes.tn[o])
            }
            Previous::Mapped { t, dim } => {
                let u = &t[i * dim..(i + 1) * dim];
                (u, norm_sqr(u))
            }
        }
    }
}

/// The shapes of the anchor `a` for the comparison with `pt` (whose shapes
/// are `now`), mapped into `mapped` when they are not the anchor's own.
pub(super) fn previous_shapes<'a>(
    a: &'a Anchor,
    pt: &Modes,
    now: &Shapes,
    mapped: &'a mut Vec<c64>,
) -> Previous<'a> {
    let kk = pt.modes[0].displacement.len();
    let dim = now.dim;
    // The previous modes' shapes, in this point's metric when it is the
    // energy whitening (whose W belongs to this point); in the anchor's own
    // metric, those are its shapes.
    let same_metric = now.energy && a.shapes.energy && same_values(&a.w, &pt.energy_whitening);
    let remap = now.energy && a.kk == kk && !same_metric;
    if !remap && a.shapes.dim == dim {
        return Previous::Own {
            shapes: &a.shapes,
            order: &a.order,
        };
    }
    mapped.clear();
    for i in 0..a.s.len() {
        if remap {
            let d = &a.disp[i * kk..(i + 1) * kk];
            whiten(&pt.energy_whitening, kk, d, mapped);
        } else {
            mapped.extend(std::iter::repeat_n(c64::new(0.0, 0.0), dim));
        }
    }
    Previous::Mapped { t: mapped, dim }
}
