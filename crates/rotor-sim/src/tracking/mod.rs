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

mod assign;
mod shapes;

pub use shapes::mac;

use faer::c64;

use crate::modes::{Modes, Whirl};
use assign::{Costs, sure_assignment};
use shapes::{Shapes, previous_shapes, rate, shapes};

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hungarian::hungarian;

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
