//! Mode tracking along a sweep: the modes of each point are assigned to the
//! tracked modes of the previous good point by minimizing, with the
//! Hungarian algorithm, `Σ (1 − MAC(u, v)) + w |s − ŝ| / ρ`, where
//! `MAC(u, v) = |uᴴv|² / (|u|²|v|²)`, `ŝ` is the previous eigenvalue
//! linearly extrapolated from the two previous good points, `ρ` the
//! spectral radius and `w` the eigenvalue weight
//! ([`crate::campbell::CampbellOptions::eigenvalue_weight`]). So each output
//! column follows one mode through crossings and veerings, not the n-th
//! lowest frequency. When each row's cheapest column beats all others by a
//! margin and the columns differ, that is the unique optimum and the
//! Hungarian algorithm is skipped (the eigenvalue term bounds the cost from
//! below, so most MACs need not be formed).
//!
//! # Tracking vectors
//!
//! The MAC compares `(p, (s/ρ) p)` per mode (the shape and its rate, in
//! units of the spectral radius ρ), where `p` is the mode shape in the
//! metric of [`TrackingMetric`]. The default is physical: the displacements
//! of the reported vectors ([`crate::modes::Mode::displacement`]) weighted by
//! the kinetic-energy metric ([`Modes::energy_whitening`]), so it depends neither
//! on the coordinates nor on which body is light. Coordinates will not do in
//! general: in the paper's (θ, φ) an eigenvector's φ part scales as 1/θ⁰
//! and flips its sense where θ⁰ changes sign, so a MAC on coordinates swaps
//! forward and backward lines there; unweighted report displacements let a
//! light body (the 300 g arm beside two 10 kg cylinders) make distinct modes
//! look alike. The rate part `(s/ρ) p` separates a planar mode (where `p` and
//! `p*` are parallel) from its conjugate twin, increasingly with `|s|/ρ`; for
//! the slowest modes the eigenvalue term does it.
//!
//! Both points of a comparison are taken in one metric, the later point's
//! `W`. Within a chunk every point carries the `W` of the chunk's first
//! point ([`crate::modes::Hint::whitening`]): `G = WᵀW` is a fixed
//! coordinate-free inner product there, the previous point's shapes are
//! already in it and are compared as they are, and `W` is factored once per
//! chunk. At a chunk's start the previous displacements are whitened again
//! with the new `W`.

use faer::c64;

use crate::dense;
use crate::hungarian::hungarian;
use crate::modes::{Modes, Whirl, is_conj_of};

/// The mode shapes compared by the tracking MAC (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackingMetric {
    /// [`TrackingMetric::Energy`] at points where the vector reports see
    /// every coordinate, else [`TrackingMetric::Mass`].
    Auto,
    /// The reported vectors' displacements `p` in the kinetic-energy metric
    /// `G` of the current point: the previous point's displacements `p'`
    /// and this point's `p` are compared as `p'ᴴ G p = (W p')ᴴ (W p)`
    /// ([`Modes::energy_whitening`]): physical, weighted by inertia, and
    /// independent of the coordinates.
    Energy,
    /// The reported vectors' amplitudes: coordinate independent; modes that
    /// move no reported vector are then told apart by eigenvalue only.
    Reports,
    /// The coordinate part whitened by the mass matrix at each point
    /// (`Lᵀ v_q`, `M = L Lᵀ`): kinetic-energy metric.
    Mass,
    /// The coordinate part as it is (Euclidean in the coordinates).
    Coordinates,
}

/// One tracked mode (one column of the Campbell diagram). Vectors have one
/// entry per spin; at failed points the numbers are NaN and the whirl `None`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedMode {
    /// Non-rotating frequency `Im s / 2π + ν_s` (Hz, signed).
    pub freq_hz: Vec<f64>,
    /// Growth rate `Re s` (1/s).
    pub re: Vec<f64>,
    /// Whirl direction ([`Whirl::Image`] where the line carries no lab motion).
    pub whirl: Vec<Option<Whirl>>,
    /// Lab weight of the line ([`crate::Mode::nr_weight`]; NaN where the
    /// point failed or no vector report moves).
    pub weight: Vec<f64>,
    /// Differential or common ([`crate::naming::label`]), when the model
    /// reports the test cylinders and the tracker was told where
    /// ([`Tracker::label_cylinders`]).
    pub label: Vec<Option<crate::naming::Label>>,
    /// MAC of the tracking vectors with the same column at the previous good
    /// point (1 at the first; low values flag an uncertain assignment, as
    /// where two modes coalesce in an instability region).
    pub mac: Vec<f64>,
}

impl TrackedMode {
    /// Remove the first `k` points (as when a sweep's leading points are
    /// dropped).
    pub fn drain_front(&mut self, k: usize) {
        self.freq_hz.drain(..k);
        self.re.drain(..k);
        self.whirl.drain(..k);
        self.weight.drain(..k);
        self.label.drain(..k);
        self.mac.drain(..k);
    }
}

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
fn norm_sqr(u: &[c64]) -> f64 {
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
fn mac_with(u: &[c64], nu: f64, v: &[c64], nv: f64) -> f64 {
    if nu == 0.0 || nv == 0.0 {
        return 0.0;
    }
    dot_conj(u, v).norm_sqr() / (nu * nv)
}

/// The MAC of the tracking vectors `(t, σ t)` and `(t', σ' t')`, from the
/// MAC of `t` and `t'` and the rates `σ = s/ρ`: `(t, σt)ᴴ(t', σ't') =
/// (1 + σ̄σ') tᴴt'`, so the rate part only rescales the shape MAC by
/// `|1 + σ̄σ'|² / ((1 + |σ|²)(1 + |σ'|²))`.
fn mac_with_rate(shape_mac: f64, sigma: c64, sigma2: c64) -> f64 {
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
struct Shapes {
    /// Per mode, the shape `t` in this point's metric (flat, `dim` each).
    t: Vec<c64>,
    /// `|t|²` per mode.
    tn: Vec<f64>,
    dim: usize,
    /// The energy whitening was used: the previous point's modes must be
    /// compared through this point's `W` applied to their displacements.
    energy: bool,
}

/// The shapes `t` of every mode of a point in `metric`.
/// `spare` lends its buffers (the shapes of an earlier point).
fn shapes(pt: &Modes, metric: TrackingMetric, spare: Shapes) -> Shapes {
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

/// Margin by which the assignment of [`sure_assignment`] beats every other
/// (far above the rounding of costs of order one, far below any real
/// difference between two assignments).
const SURE_MARGIN: f64 = 1e-9;

/// The optimal assignment when it is evident without the Hungarian
/// algorithm: when each row's cheapest column is cheaper by
/// [`SURE_MARGIN`] than every other column of the row and those columns are
/// all different, they are the unique optimum (any assignment costs at
/// least the sum of the row minima). Entry `(i, j)` costs at least
/// `w |s_j − ŝ_i| / ρ` (the MAC term is in [0, 1]), so only the entries
/// whose bound is within the margin of the row's best are evaluated (`entry`
/// gives the MAC and the cost; the MACs of the assigned entries are written
/// to `macs`). `None` when it is not evident: then the caller builds the
/// whole matrix for the Hungarian algorithm, which gives the same answer
/// whenever this one is `Some`.
fn sure_assignment(
    m: usize,
    preds: &[c64],
    eigenvalues: &[c64],
    rho: f64,
    w: f64,
    entry: &dyn Fn(usize, usize, c64) -> (f64, f64),
    macs: &mut [f64],
) -> Option<Vec<usize>> {
    let mut assign = Vec::with_capacity(m);
    let mut taken = [false; 64];
    if m > taken.len() || !(w >= 0.0 && rho > 0.0) {
        return None;
    }
    // The bounds compared on squared distances |s_j − ŝ_i|², against the
    // square of the distance at which the bound reaches the best cost plus
    // the margin (no square root or division per entry).
    let mut d2 = [0.0f64; 64];
    let reach2 = |best_c: f64| {
        let d = (best_c + SURE_MARGIN) * rho / w;
        if w > 0.0 { d * d } else { f64::INFINITY }
    };
    if !w.is_finite() {
        return None;
    }
    for (i, &pred) in preds.iter().enumerate() {
        // The column of least bound first, then the others that could beat it.
        for (d, s) in d2.iter_mut().zip(&eigenvalues[..m]) {
            *d = (s - pred).norm_sqr();
        }
        let (mut first, mut least) = (0, f64::INFINITY);
        // (A sum that is not finite: some |s − ŝ|² is not, or they are
        // huge; either way the Hungarian algorithm decides.)
        let mut sum = 0.0;
        for (j, &d) in d2[..m].iter().enumerate() {
            sum += d;
            if d < least {
                (first, least) = (j, d);
            }
        }
        if !sum.is_finite() {
            return None;
        }
        let (mc, c) = entry(i, first, pred);
        if !c.is_finite() {
            return None;
        }
        let (mut best, mut best_c, mut best_mac, mut second) = (first, c, mc, f64::INFINITY);
        let mut reach = reach2(best_c);
        for (j, &dj) in d2[..m].iter().enumerate() {
            // (Skipped entries cost more than the best so far, and the best
            // only decreases.)
            if j == first || dj > reach {
                continue;
            }
            let (mc, c) = entry(i, j, pred);
            if !c.is_finite() {
                return None;
            }
            if c < best_c {
                second = second.min(best_c);
                (best, best_c, best_mac) = (j, c, mc);
                reach = reach2(best_c);
            } else {
                second = second.min(c);
            }
        }
        if second <= best_c + SURE_MARGIN || taken[best] {
            return None;
        }
        taken[best] = true;
        macs[i * m + best] = best_mac;
        assign.push(best);
    }
    Some(assign)
}

/// Track the modes of a sweep (see the module docs). `points[k]` is `None`
/// where the analysis failed; all good points must have the same number of
/// modes.
pub fn track(
    spins_hz: &[f64],
    points: &[Option<&Modes>],
    eigenvalue_weight: f64,
    metric: TrackingMetric,
) -> Vec<TrackedMode> {
    assert_eq!(spins_hz.len(), points.len());
    let mut t = Tracker::new(spins_hz.len(), eigenvalue_weight, metric);
    for (k, pt) in points.iter().enumerate() {
        if let Some(pt) = pt {
            t.push(k, spins_hz[k], pt);
        }
    }
    t.finish()
}

/// The last good point as tracking remembers it: spin, eigenvalues and
/// displacements in column order, its shapes, and its spectral radius.
struct Anchor {
    nu: f64,
    s: Vec<c64>,
    /// The displacements of the modes, in column order (`kk` each).
    disp: Vec<c64>,
    kk: usize,
    shapes: Shapes,
    /// Column `i`'s mode is `shapes` entry `order[i]`.
    order: Vec<usize>,
    rho: f64,
    /// The point's energy whitening (the metric of `shapes` when energy).
    w: Vec<f64>,
}

/// [`track`] point by point, so a serial sweep can track each point while
/// its modes are still in cache: `push` the good points in order of spin,
/// then `finish`. The result depends only on the sequence of
/// points pushed.
pub struct Tracker {
    len: usize,
    eigenvalue_weight: f64,
    metric: TrackingMetric,
    m: usize,
    cols: Vec<TrackedMode>,
    last: Option<Anchor>,
    before: Option<(f64, Vec<c64>)>,
    cost: Vec<f64>,
    macs: Vec<f64>,
    mapped: Vec<c64>,
    sig_now: Vec<c64>,
    /// The eigenvalues of the point being pushed, contiguous.
    eig: Vec<c64>,
    preds: Vec<c64>,
    /// The buffers of the shapes of the anchor before last, for the next point's.
    spare_shapes: Shapes,
    /// Where the test cylinders are among the displacements, for labels.
    cylinders: Option<(usize, usize)>,
}

impl Tracker {
    /// A tracker for a sweep of `len` points.
    pub fn new(len: usize, eigenvalue_weight: f64, metric: TrackingMetric) -> Self {
        Tracker {
            len,
            eigenvalue_weight,
            metric,
            m: 0,
            cols: Vec::new(),
            last: None,
            before: None,
            cost: Vec::new(),
            macs: Vec::new(),
            mapped: Vec::new(),
            sig_now: Vec::new(),
            eig: Vec::new(),
            preds: Vec::new(),
            spare_shapes: Shapes::default(),
            cylinders: None,
        }
    }

    /// Label the modes differential or common from the test cylinders'
    /// displacements at these offsets ([`crate::naming::cylinder_offsets`]).
    pub fn label_cylinders(&mut self, offsets: Option<(usize, usize)>) {
        self.cylinders = offsets;
    }

    /// The good point `k` (of the `len`) at spin `nu`. Panics if `k` is out
    /// of range or the point has a different number of modes than the first.
    pub fn push(&mut self, k: usize, nu: f64, pt: &Modes) {
        assert!(k < self.len, "point {k} of a sweep of {}", self.len);
        let last = self.last.take();
        if last.is_none() {
            self.start(pt.modes.len());
        }
        assert_eq!(
            pt.modes.len(),
            self.m,
            "all points must have the same number of modes"
        );
        let now = shapes(pt, self.metric, std::mem::take(&mut self.spare_shapes));
        let assign = match &last {
            None => (0..self.m).collect(),
            Some(a) => self.assign(a, nu, pt, &now),
        };
        self.record(k, pt, &assign, last.is_none());
        self.remember(last, nu, pt, now, assign);
    }

    /// Columns for a sweep whose points have `m` modes.
    fn start(&mut self, m: usize) {
        self.m = m;
        let len = self.len;
        self.cols = (0..m)
            .map(|_| TrackedMode {
                freq_hz: vec![f64::NAN; len],
                re: vec![f64::NAN; len],
                whirl: vec![None; len],
                weight: vec![f64::NAN; len],
                label: vec![None; len],
                mac: vec![f64::NAN; len],
            })
            .collect();
        self.cost = vec![0.0; m * m];
        self.macs = vec![0.0; m * m];
    }

    /// The column of each of the modes of `pt` (at spin `nu`, with the
    /// shapes `now`), after the anchor `a`; the MACs of the assigned
    /// entries in `self.macs`.
    fn assign(&mut self, a: &Anchor, nu: f64, pt: &Modes, now: &Shapes) -> Vec<usize> {
        let m = self.m;
        self.predict(a, nu);
        let prev = previous_shapes(a, pt, now, &mut self.mapped);
        self.sig_now.clear();
        self.sig_now
            .extend(pt.modes.iter().map(|md| rate(md.s, pt.spectral_radius)));
        self.eig.clear();
        self.eig.extend(pt.modes.iter().map(|md| md.s));
        let costs = Costs {
            prev,
            now,
            anchor: a,
            sig_now: &self.sig_now,
            eig: &self.eig,
            rho: a.rho.max(pt.spectral_radius).max(f64::MIN_POSITIVE),
            weight: self.eigenvalue_weight,
        };
        let entry = |i: usize, j: usize, pred: c64| costs.entry(i, j, pred);
        let (preds, cost) = (&self.preds, &mut self.cost);
        let sure = sure_assignment(
            m,
            preds,
            costs.eig,
            costs.rho,
            costs.weight,
            &entry,
            &mut self.macs,
        );
        match sure {
            Some(assign) => {
                // Debug builds (the tests) check the shortcut.
                if cfg!(debug_assertions) {
                    let mut check = vec![0.0; m * m];
                    let full = costs.hungarian(preds, &mut check, cost);
                    assert_eq!(full, assign, "sure assignment at {nu} Hz");
                }
                assign
            }
            None => costs.hungarian(preds, &mut self.macs, cost),
        }
    }

    /// The predicted eigenvalue of each column at spin `nu` into
    /// `self.preds`: the anchor's, linearly extrapolated from the point
    /// before it (by at most four spacings).
    fn predict(&mut self, a: &Anchor, nu: f64) {
        let ratio = match &self.before {
            Some((nu0, _)) if a.nu != *nu0 => (nu - a.nu) / (a.nu - nu0),
            _ => 0.0,
        };
        let ratio = if ratio.is_finite() && ratio.abs() <= 4.0 {
            ratio
        } else {
            0.0
        };
        self.preds.clear();
        self.preds.extend((0..self.m).map(|i| match &self.before {
            Some((_, s0)) => a.s[i] + (a.s[i] - s0[i]) * ratio,
            None => a.s[i],
        }));
    }

    /// Write the assigned modes of point `k` into the columns.
    fn record(&mut self, k: usize, pt: &Modes, assign: &[usize], first: bool) {
        let m = self.m;
        for (i, &j) in assign.iter().enumerate() {
            let md = &pt.modes[j];
            let col = &mut self.cols[i];
            col.freq_hz[k] = md.freq_hz;
            col.re[k] = md.re;
            col.whirl[k] = Some(md.whirl);
            col.weight[k] = md.nr_weight;
            col.label[k] = self
                .cylinders
                .and_then(|c| crate::naming::label(&md.displacement, c));
            col.mac[k] = if first { 1.0 } else { self.macs[i * m + j] };
        }
    }

    /// Make `pt` the anchor (in column order `assign`, with its shapes
    /// `now`), reusing the buffers of the old anchor `last`.
    fn remember(
        &mut self,
        last: Option<Anchor>,
        nu: f64,
        pt: &Modes,
        now: Shapes,
        assign: Vec<usize>,
    ) {
        let (mut s_now, mut disp, mut w) = match last {
            Some(a) => {
                let old = self.before.replace((a.nu, a.s));
                self.spare_shapes = a.shapes;
                (old.map(|(_, s)| s).unwrap_or_default(), a.disp, a.w)
            }
            None => (Vec::new(), Vec::new(), Vec::new()),
        };
        w.clear();
        w.extend_from_slice(&pt.energy_whitening);
        s_now.clear();
        s_now.extend(assign.iter().map(|&j| pt.modes[j].s));
        let kk = pt.modes.first().map_or(0, |md| md.displacement.len());
        disp.clear();
        for &j in &assign {
            let d = &pt.modes[j].displacement;
            if d.len() == kk {
                disp.extend_from_slice(d);
            } else {
                disp.extend(std::iter::repeat_n(c64::new(0.0, 0.0), kk));
            }
        }
        self.last = Some(Anchor {
            nu,
            s: s_now,
            disp,
            kk,
            shapes: now,
            order: assign,
            rho: pt.spectral_radius,
            w,
        });
    }

    /// The tracked modes (none when no point was pushed).
    pub fn finish(self) -> Vec<TrackedMode> {
        self.cols
    }
}

/// `s / ρ` (0 when `ρ` is not positive): the rate part of a tracking vector.
fn rate(s: c64, rho: f64) -> c64 {
    if rho > 0.0 {
        s / rho
    } else {
        c64::new(0.0, 0.0)
    }
}

/// The anchor's shapes as the current point compares them: its own, when
/// they are in the current point's metric, else its displacements mapped
/// into it (zeros where there is no common metric).
enum Previous<'a> {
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
    fn shape(&self, i: usize) -> (&[c64], f64) {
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
fn previous_shapes<'a>(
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

/// The cost of assigning mode `j` of the current point to column `i`:
/// `(1 − MAC) + w |s_j − ŝ_i| / ρ`.
struct Costs<'a> {
    prev: Previous<'a>,
    now: &'a Shapes,
    anchor: &'a Anchor,
    /// `s / ρ` of the current point's modes.
    sig_now: &'a [c64],
    /// The current point's eigenvalues.
    eig: &'a [c64],
    rho: f64,
    weight: f64,
}

impl Costs<'_> {
    /// The MAC and the cost of entry `(i, j)`, with `pred` column `i`'s
    /// predicted eigenvalue.
    fn entry(&self, i: usize, j: usize, pred: c64) -> (f64, f64) {
        let (u, nu) = self.prev.shape(i);
        let dim = self.now.dim;
        let v = &self.now.t[j * dim..(j + 1) * dim];
        let a = self.anchor;
        let mc = mac_with_rate(
            mac_with(u, nu, v, self.now.tn[j]),
            rate(a.s[i], a.rho),
            self.sig_now[j],
        );
        let c = (1.0 - mc) + self.weight * (self.eig[j] - pred).norm_sqr().sqrt() / self.rho;
        (mc, c)
    }

    /// The optimal assignment by the Hungarian algorithm on the whole cost
    /// matrix (into `cost`), with every MAC in `macs`.
    fn hungarian(&self, preds: &[c64], macs: &mut [f64], cost: &mut [f64]) -> Vec<usize> {
        let m = preds.len();
        for i in 0..m {
            for j in 0..m {
                let (mc, c) = self.entry(i, j, preds[i]);
                macs[i * m + j] = mc;
                cost[i * m + j] = c;
            }
        }
        hungarian(cost, m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whenever the shortcut assignment gives an answer, it is the
    /// Hungarian algorithm's on the whole cost matrix (a property the sweep
    /// relies on in every build), over eigenvalue sets from well separated
    /// to nearly coincident, with MAC terms of every size.
    #[test]
    fn sure_assignment_agrees_with_the_hungarian_algorithm() {
        let m = 8;
        let (mut sure, mut declined) = (0, 0);
        for case in 0..400u64 {
            // A small deterministic generator (splitmix64).
            let mut state = case.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0x2545_f491_4f6c_dd1d;
            let mut next = || {
                state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                (z ^ (z >> 31)) as f64 / u64::MAX as f64
            };
            let spread = [1e-3, 0.05, 0.5, 3.0][(case % 4) as usize];
            let eig: Vec<c64> = (0..m)
                .map(|j| c64::new(-0.1 * next(), j as f64 * spread + 0.1 * next()))
                .collect();
            let preds: Vec<c64> = eig
                .iter()
                .map(|s| s + c64::new(0.02 * next(), 0.3 * spread * (next() - 0.5)))
                .collect();
            // MACs near 1 on the diagonal, off it small to as large.
            let off = [0.05, 0.3, 0.9][(case % 3) as usize];
            let shape: Vec<f64> = (0..m * m)
                .map(|e| {
                    if e / m == e % m {
                        0.8 + 0.2 * next()
                    } else {
                        off * next()
                    }
                })
                .collect();
            let (rho, w) = (
                m as f64 * spread + 1.0,
                [0.0, 0.5, 1.0, 4.0][(case / 4 % 4) as usize],
            );
            let entry = |i: usize, j: usize, pred: c64| {
                let mc = shape[i * m + j];
                (mc, (1.0 - mc) + w * (eig[j] - pred).norm() / rho)
            };
            let mut macs = vec![0.0; m * m];
            let Some(assign) = sure_assignment(m, &preds, &eig, rho, w, &entry, &mut macs) else {
                declined += 1;
                continue;
            };
            sure += 1;
            let cost: Vec<f64> = (0..m * m)
                .map(|e| entry(e / m, e % m, preds[e / m]).1)
                .collect();
            assert_eq!(assign, hungarian(&cost, m), "case {case}");
            for (i, &j) in assign.iter().enumerate() {
                assert_eq!(macs[i * m + j], shape[i * m + j]);
            }
        }
        assert!(
            sure > 50 && declined > 20,
            "{sure} sure, {declined} declined"
        );
    }
}
