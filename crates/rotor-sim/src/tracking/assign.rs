//! The assignment of a point's modes to the columns: the costs, and the
//! assignment that is evident without the Hungarian algorithm.

use faer::c64;

use super::Anchor;
use super::shapes::{Previous, Shapes, mac_with, mac_with_rate, rate};
use crate::hungarian::hungarian;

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
pub(super) fn sure_assignment(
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

/// The cost of assigning mode `j` of the current point to column `i`:
/// `(1 − MAC) + w |s_j − ŝ_i| / ρ`.
pub(super) struct Costs<'a> {
    pub(super) prev: Previous<'a>,
    pub(super) now: &'a Shapes,
    pub(super) anchor: &'a Anchor,
    /// `s / ρ` of the current point's modes.
    pub(super) sig_now: &'a [c64],
    /// The current point's eigenvalues.
    pub(super) eig: &'a [c64],
    pub(super) rho: f64,
    pub(super) weight: f64,
}

impl Costs<'_> {
    /// The MAC and the cost of entry `(i, j)`, with `pred` column `i`'s
    /// predicted eigenvalue.
    pub(super) fn entry(&self, i: usize, j: usize, pred: c64) -> (f64, f64) {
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
    pub(super) fn hungarian(
        &self,
        preds: &[c64],
        macs: &mut [f64],
        cost: &mut [f64],
    ) -> Vec<usize> {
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
