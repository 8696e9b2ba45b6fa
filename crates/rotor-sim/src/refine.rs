//! Eigenpairs by continuation along a sweep: the eigenpairs at the previous
//! spin, refined by Newton's method on the quadratic eigenproblem.
//!
//! The state matrix (interleaved, [`crate::linear::state_matrix`]) has rows
//! `q̇_j = q̇_j` and `q̈ = K q + C q̇` with `K`, `C` (`n × n`) the rows of
//! `M⁻¹[A2 + A1 | C2 + B1]`. Its eigenpairs are `s`, `v = (u_j, s u_j)_j`
//! with `P(s) u = (s² I − s C − K) u = 0`. From a previous eigenpair
//! `(s, u)`, scaled so that its largest entry `u_r = 1`, Newton's method on
//! `F(s, u) = P(s) u` with the unknowns `s` and `u_j` (`j ≠ r`) solves
//! `J δ = −F`, `J = P(s)` with column `r` replaced by `P'(s) u = (2s I − C) u`:
//! an `n × n` complex solve (n = 6 for GGG) instead of a `2n × 2n` QR
//! iteration. The start is the previous eigenpair, extrapolated (by a
//! polynomial in spin of degree up to four) through its predecessors at the
//! [`HISTORY`] points before where those are unambiguous. While the steps contract well
//! (`q = δ_k / δ_{k−1} ≤ 0.1`) the next step reuses the factorization of `J`
//! (simplified Newton, about half the work). It stops when a step was below
//! `1e-12` (relative), or from the second step on, when the estimated
//! remaining error `q δ_k` is below `1e-15` with `q ≤ 0.1`: the result is
//! then at rounding level. Near a double root Newton converges only linearly
//! (`q ≈ ½`), and a small step alone would stop it early.
//!
//! All eigenpairs of a point iterate together, step by step (the
//! factorizations column by column across them, the substitutions too), so
//! that their dependency chains overlap; each takes exactly the steps it
//! would take alone.
//!
//! The refinement is accepted only as a whole ([`refine`] returns `None`
//! otherwise, and the caller runs the QR path):
//! * every eigenpair converged within [`MAX_ITER`] steps;
//! * complex eigenvalues stayed complex (`|Im s| > CLUSTER_RTOL ρ`), so a pair
//!   that has just become two real eigenvalues is not followed on one of them;
//! * the 2n eigenvalues (with conjugates) are pairwise separated by more than
//!   [`crate::eigen::CLUSTER_RTOL`]` · ρ`: two starts that converged to
//!   the same eigenvalue would leave another one missing;
//! * their sum equals `trace A` to `1e-10 · 2n · ρ`.
//!
//! Distinct roots of `det P(s)`, 2n of them, are all the eigenvalues. The
//! caller also checks every eigenpair's residual `‖A v − s v‖`.
//!
//! The solves run on stack arrays: of exactly `n` for `n ≤ 8` (loops
//! unrolled), of capacity 16 or 32 up to [`MAX_N`] (larger models are
//! declined, and get their eigenpairs from scratch at every point);
//! compiled for AVX2 as well where the CPU has it (the same results to the
//! bit, see `wide_fn!` in lib.rs).

use faer::c64;
use nalgebra::DMatrix;

use crate::dense::{lu_back_step, lu_factor_step, lu_forward_step};
use crate::eigen::CLUSTER_RTOL;
use crate::linear::is_interleaved;
use crate::pool;

/// The eigenpairs of an earlier point of a sweep, as the continuation reads
/// them ([`crate::modes::Modes`] is one), sorted by `Im s`.
pub trait Eigenpairs {
    /// The spin (Hz) of the point.
    fn spin_hz(&self) -> f64;
    /// The number of eigenpairs.
    fn count(&self) -> usize;
    /// Eigenvalue `i`.
    fn value(&self, i: usize) -> c64;
    /// Right eigenvector `i` (interleaved state).
    fn vector(&self, i: usize) -> &[c64];
}

/// Most points of a sweep's history that the starts are extrapolated
/// through (a quartic in spin: with spacings of a thousandth of the range,
/// about half the eigenpairs of GGG then converge in one Newton step).
pub const HISTORY: usize = 5;

/// The nearest (`best`, at squared distance `d1`) and the second nearest
/// (`d2`) of the eigenvalues of `modes` to `cur` (`usize::MAX` when there
/// are none), the first of equally near ones being the nearest. Modes come
/// sorted by frequency, so by `Im s`: the search starts at index `start`
/// (the mode's index at the next point, usually its index here too) and
/// goes each way until `Im s` alone is farther than `d2` (with a margin for
/// ties of the frequency, where the order is by `Re s`), which finds what a
/// scan of all would.
fn nearest_two<P: Eigenpairs + ?Sized>(modes: &P, cur: c64, start: usize) -> (usize, f64, f64) {
    // (best, d1, d2) so far, and the next candidate j at squared distance d.
    let visit = |(best, d1, d2): (usize, f64, f64), j: usize, d: f64| {
        if d < d1 || (d == d1 && j < best) {
            (j, d, d1)
        } else {
            (best, d1, if d < d2 { d } else { d2 })
        }
    };
    let beyond = |di: f64, d2: f64| di > 0.0 && di * di > d2 * (1.0 + 1e-6);
    let start = start.min(modes.count());
    let mut found = (usize::MAX, f64::INFINITY, f64::INFINITY);
    for j in start..modes.count() {
        let s = modes.value(j);
        if beyond(s.im - cur.im, found.2) {
            break;
        }
        found = visit(found, j, (s - cur).norm_sqr());
    }
    for j in (0..start).rev() {
        let s = modes.value(j);
        if beyond(cur.im - s.im, found.2) {
            break;
        }
        found = visit(found, j, (s - cur).norm_sqr());
    }
    // Debug builds (the tests) check it against the scan of all.
    if cfg!(debug_assertions) {
        let all = (0..modes.count()).fold((usize::MAX, f64::INFINITY, f64::INFINITY), |f, j| {
            visit(f, j, (modes.value(j) - cur).norm_sqr())
        });
        assert_eq!(
            (all.0, all.1.to_bits(), all.2.to_bits()),
            (found.0, found.1.to_bits(), found.2.to_bits())
        );
    }
    found
}

/// Most Newton steps per eigenpair.
pub const MAX_ITER: usize = 12;

/// Stop after a step `|δs| ≤ STEP_FLOOR (|s| + 10⁻³ ρ)` and
/// `max |δu| ≤ STEP_FLOOR` (rounding level of these relative steps).
const STEP_FLOOR: f64 = 1e-12;

/// Refine eigenpairs of nearby state matrices to eigenpairs of `a` (at spin
/// `spin_hz`). `history` holds the modes at one to [`HISTORY`] previous
/// spins, newest first (more are ignored): the newest are the starts, and
/// each is extrapolated (by the polynomial in spin through it and its
/// predecessors) where those are unambiguous. Complex pairs come as `s`, `s̄`
/// with conjugate vectors. `None` when `a` is not an interleaved state
/// matrix of order `2n` with `n ≤` [`MAX_N`], or any acceptance test of the
/// module docs fails.
pub fn refine<P: Eigenpairs>(
    a: &DMatrix<f64>,
    spin_hz: f64,
    history: &[&P],
) -> Option<(Vec<c64>, Vec<Vec<c64>>)> {
    if !is_interleaved(a) {
        return None;
    }
    refine_interleaved(a, spin_hz, history)
}

/// [`refine`] for a state matrix already known to be interleaved
/// ([`is_interleaved`]).
pub(crate) fn refine_interleaved<P: Eigenpairs>(
    a: &DMatrix<f64>,
    spin_hz: f64,
    history: &[&P],
) -> Option<(Vec<c64>, Vec<Vec<c64>>)> {
    let prev = history.first()?;
    let n2 = a.nrows();
    if prev.count() != n2 {
        return None;
    }
    let (n, col) = (n2 / 2, a.as_slice());
    // Arrays of exactly n up to 8 (loops unrolled), then of 16 or MAX_N.
    match n {
        1 => refine_wide::<1, P>(col, n, spin_hz, history),
        2 => refine_wide::<2, P>(col, n, spin_hz, history),
        3 => refine_wide::<3, P>(col, n, spin_hz, history),
        4 => refine_wide::<4, P>(col, n, spin_hz, history),
        5 => refine_wide::<5, P>(col, n, spin_hz, history),
        6 => refine_wide::<6, P>(col, n, spin_hz, history),
        7 => refine_wide::<7, P>(col, n, spin_hz, history),
        8 => refine_wide::<8, P>(col, n, spin_hz, history),
        9..=16 => refine_wide::<16, P>(col, n, spin_hz, history),
        _ if n <= MAX_N => refine_wide::<MAX_N, P>(col, n, spin_hz, history),
        _ => None,
    }
}

/// [`refine_n`], compiled for AVX2 as well and run so where the CPU has it
/// (the same results to the bit, see `wide_fn!` in lib.rs).
fn refine_wide<const CAP: usize, P: Eigenpairs>(
    col: &[f64],
    n: usize,
    spin_hz: f64,
    history: &[&P],
) -> Option<(Vec<c64>, Vec<Vec<c64>>)> {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        unsafe fn wide<const CAP: usize, P: Eigenpairs>(
            col: &[f64],
            n: usize,
            spin_hz: f64,
            history: &[&P],
        ) -> Option<(Vec<c64>, Vec<Vec<c64>>)> {
            refine_n::<CAP, P>(col, n, spin_hz, history)
        }
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { wide::<CAP, P>(col, n, spin_hz, history) };
    }
    refine_n::<CAP, P>(col, n, spin_hz, history)
}

/// Largest `n` (coordinates) that [`refine`] handles: its Newton solves run
/// on arrays on the stack, compiled for each size up to 8 (with their loops
/// unrolled) and for capacities 16 and 32. Larger models get their
/// eigenpairs from scratch at every point.
pub const MAX_N: usize = 32;

/// Row-major `CAP × CAP` real matrix.
type Real<const CAP: usize> = [[f64; CAP]; CAP];

const ZERO: c64 = c64::new(0.0, 0.0);
const ONE: c64 = c64::new(1.0, 0.0);

/// [`refine`] for the column-major interleaved state matrix `col` of order
/// `2n`, on arrays of capacity `CAP ≥ n` (inlined into [`refine_wide`]).
#[inline(always)]
fn refine_n<const CAP: usize, P: Eigenpairs>(
    col: &[f64],
    n: usize,
    spin_hz: f64,
    history: &[&P],
) -> Option<(Vec<c64>, Vec<Vec<c64>>)> {
    let prev = history.first()?;
    if n > CAP || (CAP <= 8 && n != CAP) {
        return None;
    }
    // The exact sizes (up to 8) are the capacity: every loop's trip count
    // is then known at compile time.
    let n = if CAP <= 8 { CAP } else { n };
    let n2 = 2 * n;
    let col = &col[..n2 * n2];
    let mut kk: Real<CAP> = [[0.0; CAP]; CAP];
    let mut cc: Real<CAP> = [[0.0; CAP]; CAP];
    for i in 0..n {
        for j in 0..n {
            kk[i][j] = col[(2 * j) * n2 + 2 * i + 1];
            cc[i][j] = col[(2 * j + 1) * n2 + 2 * i + 1];
        }
    }
    let rho_prev = (0..prev.count())
        .fold(0.0f64, |m, i| m.max(prev.value(i).norm_sqr()))
        .sqrt();
    let mut vals = pool::spare_buffer();
    vals.reserve(n2);
    let mut vecs = Vec::with_capacity(n2);
    let mut weights: Weights = [None; HISTORY + 1];
    // The starts of all eigenpairs (one per conjugate pair), then Newton on
    // all of them in lockstep, then the vectors.
    let mut pairs: Vec<Pair<CAP>> = Vec::with_capacity(n2);
    for at in 0..prev.count() {
        let (s0, v0) = (&prev.value(at), prev.vector(at));
        if s0.im < 0.0 {
            continue; // the conjugate of another one
        }
        if v0.len() != n2 {
            return None;
        }
        let (s_start, u) = predict::<CAP, P>(n, spin_hz, (at, *s0), v0, history, &mut weights)?;
        pairs.push(Pair::EMPTY);
        pairs.last_mut()?.start(n, u, s_start, *s0)?;
    }
    solve_all::<CAP>(n, &kk, &cc, &mut pairs, rho_prev)?;
    for pair in &pairs {
        let (s0, s, u) = (&pair.prev, pair.s, &pair.u);
        let mut v = pool::spare_buffer();
        v.reserve(n2);
        for x in &u[..n] {
            v.push(*x);
            v.push(s * x);
        }
        if s0.im > 0.0 {
            let mut conj = pool::spare_buffer();
            conj.extend(v.iter().map(|x| x.conj()));
            vals.push(s);
            vals.push(s.conj());
            vecs.push(v);
            vecs.push(conj);
        } else {
            vals.push(s);
            vecs.push(v);
        }
    }
    if vals.len() != n2 {
        return None;
    }
    let rho = vals.iter().fold(0.0f64, |m, s| m.max(s.norm_sqr())).sqrt();
    let gap = CLUSTER_RTOL * rho;
    let gap2 = gap * gap;
    for (i, si) in vals.iter().enumerate() {
        if si.im != 0.0 && si.im.abs() <= gap {
            return None;
        }
        for sj in &vals[i + 1..] {
            let conj_pair = si.im != 0.0 && *sj == si.conj();
            if !conj_pair && (si - sj).norm_sqr() <= gap2 {
                return None;
            }
        }
    }
    let trace: f64 = (0..n).map(|j| cc[j][j]).sum();
    let sum: f64 = vals.iter().map(|s| s.re).sum();
    let trace_ok = (sum - trace).abs() <= 1e-10 * n2 as f64 * rho.max(f64::MIN_POSITIVE);
    if !trace_ok {
        return None;
    }
    Some((vals, vecs))
}

/// The Lagrange weights at this point's spin through the first `m` points of
/// the history, by `m`, as far as computed (`Some(None)`: not finite).
type Weights = [Option<Option<[f64; HISTORY]>>; HISTORY + 1];

/// The start for the eigenpair `(s1, v1)` of `history[0]`: `u`, scaled so
/// that its largest entry is 1, and the eigenvalue, both extrapolated to
/// `spin_hz` by the Lagrange polynomial through `s1`'s predecessors in the
/// older points of `history`. A predecessor is the eigenvalue nearest the
/// one after it, if at most a quarter of the distance to the next nearest
/// and of the same kind (`Im s` positive, or zero); the chain stops at the
/// first ambiguous one. `None` when `u1` vanishes.
#[inline(always)]
fn predict<const CAP: usize, P: Eigenpairs>(
    n: usize,
    spin_hz: f64,
    (at1, s1): (usize, c64),
    v1: &[c64],
    history: &[&P],
    weights: &mut Weights,
) -> Option<(c64, [c64; CAP])> {
    let v1 = &v1[..2 * n];
    let r = (0..n).max_by(|&i, &j| v1[2 * i].norm_sqr().total_cmp(&v1[2 * j].norm_sqr()))?;
    if v1[2 * r].norm_sqr() == 0.0 {
        return None;
    }
    let k1 = v1[2 * r].inv();
    let mut u = [ZERO; CAP];
    for (u, x) in u.iter_mut().zip(v1.iter().step_by(2)) {
        *u = x * k1;
    }
    u[r] = ONE;
    // The chain of predecessors: spins, eigenvalues, scaled u's.
    let mut nus = [history[0].spin_hz(); HISTORY];
    let mut ss = [s1; HISTORY];
    let mut hist = [[ZERO; CAP]; HISTORY - 1];
    let mut m = 1;
    let mut at = at1;
    for pt in history.iter().skip(1).take(HISTORY - 1) {
        let cur = ss[m - 1];
        let (best, d1, d2) = nearest_two(*pt, cur, at);
        at = best;
        if best == usize::MAX || d1 > d2 / 16.0 {
            break;
        }
        let s0 = pt.value(best);
        let v0 = pt.vector(best);
        if (s0.im > 0.0) != (cur.im > 0.0)
            || (s0.im == 0.0) != (cur.im == 0.0)
            || v0.len() != 2 * n
            || v0[2 * r].norm_sqr() == 0.0
        {
            break;
        }
        let k0 = v0[2 * r].inv();
        for (h, x) in hist[m - 1].iter_mut().zip(v0.iter().step_by(2)) {
            *h = x * k0;
        }
        nus[m] = pt.spin_hz();
        ss[m] = s0;
        m += 1;
    }
    // Extrapolate only a short way (at most 4 spacings).
    let h = (spin_hz - nus[0]).abs();
    if m == 1 || h.is_nan() || h > 4.0 * (nus[0] - nus[1]).abs() {
        return Some((s1, u));
    }
    // (The nodes are the first m points of the history for every
    // eigenpair, so the weights are computed once per point and length.)
    let w = *weights[m].get_or_insert_with(|| crate::lagrange_weights(&nus[..m], spin_hz));
    let Some(w) = w else {
        return Some((s1, u));
    };
    let s: c64 = (0..m).map(|k| ss[k] * w[k]).sum();
    for (j, u) in u[..n].iter_mut().enumerate() {
        let mut x = *u * w[0];
        for (k, wk) in w.iter().enumerate().take(m).skip(1) {
            x += hist[k - 1][j] * wk;
        }
        *u = x;
    }
    u[r] = ONE;
    Some((s, u))
}

/// One eigenpair's Newton iteration on `P(s) u = 0` (see the module docs):
/// `u[r] = 1` kept fixed for its largest entry `r`, with its factorization
/// of `J` for the simplified steps.
struct Pair<const CAP: usize> {
    /// The eigenvalue at the previous point (which of a conjugate pair).
    prev: c64,
    /// The start's eigenvalue (a real one stays real).
    s0: c64,
    s: c64,
    u: [c64; CAP],
    r: usize,
    jac: [[c64; CAP]; CAP],
    piv: [usize; CAP],
    /// `−F(s, u)`, then the Newton step.
    rhs: [c64; CAP],
    last_step: f64,
    refactor: bool,
    converged: bool,
}

impl<const CAP: usize> Pair<CAP> {
    /// Before [`Pair::start`] (filled in place: no copies of `J`).
    const EMPTY: Self = Pair {
        prev: ZERO,
        s0: ZERO,
        s: ZERO,
        u: [ZERO; CAP],
        r: 0,
        jac: [[ZERO; CAP]; CAP],
        piv: [0; CAP],
        rhs: [ZERO; CAP],
        last_step: f64::INFINITY,
        refactor: true,
        converged: false,
    };

    /// Start the iteration from `(s0, u)`, `u` scaled so that its largest
    /// entry is 1 (`None` when `u` vanishes).
    #[inline(always)]
    fn start(&mut self, n: usize, mut u: [c64; CAP], s0: c64, prev: c64) -> Option<()> {
        let r = (0..n).max_by(|&i, &j| u[i].norm_sqr().total_cmp(&u[j].norm_sqr()))?;
        let ur = u[r];
        if ur.norm_sqr() == 0.0 {
            return None;
        }
        let scale = ur.inv();
        u[..n].iter_mut().for_each(|x| *x *= scale);
        u[r] = ONE;
        (self.prev, self.s0, self.s, self.u, self.r) = (prev, s0, s0, u, r);
        Some(())
    }

    /// The residual `−F` of this step into `rhs`, and `J` when it is
    /// refactored.
    #[inline(always)]
    fn residual(&mut self, n: usize, kk: &Real<CAP>, cc: &Real<CAP>) {
        let (s, u, r) = (self.s, &self.u, self.r);
        let s2 = s * s;
        // C u and K u, then F = s² u − s C u − K u and P'(s) u = 2s u − C u.
        let mut cu_ = [ZERO; CAP];
        for i in 0..n {
            let (mut cu, mut ku) = (ZERO, ZERO);
            for j in 0..n {
                cu += u[j] * cc[i][j];
                ku += u[j] * kk[i][j];
            }
            cu_[i] = cu;
            self.rhs[i] = -(s2 * u[i] - s * cu - ku);
        }
        if self.refactor {
            // J = P(s) with column r replaced by P'(s) u.
            let jac = &mut self.jac;
            for i in 0..n {
                for j in 0..n {
                    jac[i][j] = -(s * cc[i][j]) - kk[i][j];
                }
                jac[i][i] += s2;
                jac[i][r] = 2.0 * s * u[i] - cu_[i];
            }
        }
    }

    /// Take the step solved for in `rhs` (by `crate::dense`'s LU) and
    /// test for convergence (`None` when it fails).
    #[inline(always)]
    fn update(&mut self, n: usize, rho: f64) -> Option<()> {
        if !self.rhs[..n]
            .iter()
            .all(|x| x.re.is_finite() && x.im.is_finite())
        {
            return None;
        }
        let (r, rhs) = (self.r, &self.rhs);
        let ds = rhs[r];
        let mut du = 0.0f64;
        for (j, (uj, dj)) in self.u[..n].iter_mut().zip(rhs).enumerate() {
            if j != r {
                *uj += dj;
                du = du.max(dj.norm_sqr());
            }
        }
        let mut s = self.s + ds;
        if !(s.re.is_finite() && s.im.is_finite()) {
            return None;
        }
        if self.s0.im == 0.0 {
            s.im = 0.0; // a real eigenvalue stays real (its vector too)
        }
        self.s = s;
        // The step, relative, and its contraction q against the last.
        // The remaining error is about q · step / (1 − q), for Newton
        // steps (quadratic: q shrinks with the step) and for simplified
        // ones with the last factorization (linear, q ≈ the error of
        // the point where J was factored) alike. Converged when that is
        // below 1e-15 with q ≤ 0.1, or the step is at rounding level.
        // Near a double root Newton converges only linearly (q ≈ ½),
        // where a small step alone would stop it early.
        let step = (ds.norm_sqr().sqrt() / (s.norm_sqr().sqrt() + 1e-3 * rho)).max(du.sqrt());
        // (No contraction is known after the first step.)
        let last_step = self.last_step;
        let q = step / last_step;
        let contracting = last_step.is_finite() && q <= 0.1 && step <= 1e-5;
        if step <= STEP_FLOOR || (contracting && q * step <= 0.9e-15) {
            self.converged = true;
            return Some(());
        }
        // Reuse the factorization while it contracts well (or, after a
        // small first step, to learn how well it does).
        self.refactor = !(contracting || (!last_step.is_finite() && step <= 1e-5));
        self.last_step = step;
        Some(())
    }
}

/// Newton on all `pairs` at once (see [`Pair`]), with `K` and `C` the rows
/// of the state matrix: each step of every eigenpair still iterating, the
/// factorizations in lockstep (the steps of `crate::dense`'s LU, column by
/// column across the eigenpairs, so that their dependency chains overlap;
/// the solves too). Each eigenpair takes the same steps, to the bit, as
/// alone. `None` when any fails or does not converge in
/// [`MAX_ITER`] steps.
#[inline(always)]
fn solve_all<const CAP: usize>(
    n: usize,
    kk: &Real<CAP>,
    cc: &Real<CAP>,
    pairs: &mut [Pair<CAP>],
    rho: f64,
) -> Option<()> {
    for _ in 0..MAX_ITER {
        let mut active = false;
        for p in pairs.iter_mut().filter(|p| !p.converged) {
            p.residual(n, kk, cc);
            active = true;
        }
        if !active {
            return Some(());
        }
        for k in 0..n {
            for p in pairs.iter_mut().filter(|p| !p.converged && p.refactor) {
                if !lu_factor_step(n, CAP, p.jac.as_flattened_mut(), &mut p.piv, k) {
                    return None;
                }
            }
        }
        for k in 0..n {
            for p in pairs.iter_mut().filter(|p| !p.converged) {
                lu_forward_step(n, CAP, p.jac.as_flattened(), &p.piv, &mut p.rhs, 1, k);
            }
        }
        for i in (0..n).rev() {
            for p in pairs.iter_mut().filter(|p| !p.converged) {
                lu_back_step(n, CAP, p.jac.as_flattened(), &mut p.rhs, 1, i);
            }
        }
        for p in pairs.iter_mut().filter(|p| !p.converged) {
            p.update(n, rho)?;
        }
    }
    pairs.iter().all(|p| p.converged).then_some(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{ModelInfo, ReportInfo};
    use crate::modes::{ModeOptions, modes_of_state};

    const N: usize = 4;

    /// An interleaved state matrix (n coordinates) with gyroscopic coupling
    /// and damping, varying with `t` like a spin sweep (complex pairs
    /// throughout).
    fn state_n(n: usize, t: f64) -> DMatrix<f64> {
        let n2 = 2 * n;
        let mut a = DMatrix::zeros(n2, n2);
        for i in 0..n {
            a[(2 * i, 2 * i + 1)] = 1.0;
            for j in 0..n {
                let k = if i == j {
                    -((1 + i) as f64).powi(2) * (1.0 + 0.3 * t)
                } else {
                    0.1 + 0.05 * t * (i + 2 * j) as f64
                };
                let c = if i == j {
                    -0.02
                } else {
                    0.4 * (1.0 + t) * (i as f64 - j as f64)
                };
                a[(2 * i + 1, 2 * j)] = k;
                a[(2 * i + 1, 2 * j + 1)] = c;
            }
        }
        a
    }

    fn state(t: f64) -> DMatrix<f64> {
        state_n(N, t)
    }

    fn info() -> ModelInfo {
        info_n(N)
    }

    fn info_n(n: usize) -> ModelInfo {
        ModelInfo {
            name: "wide".into(),
            coordinates: (0..n).map(|i| format!("q{i}")).collect(),
            rates: (0..n).map(|i| format!("q{i}_dot")).collect(),
            spin: "w".into(),
            initial_guess: vec![0.0; n],
            reports: vec![ReportInfo {
                name: "R".into(),
                dim: 3,
            }],
            ..Default::default()
        }
    }

    fn bits(v: &[c64]) -> Vec<(u64, u64)> {
        v.iter().map(|x| (x.re.to_bits(), x.im.to_bits())).collect()
    }

    /// The AVX2 build of the refinement and of the mode construction (taken
    /// when the CPU has it) computes exactly what the baseline build does.
    #[test]
    fn wide_and_baseline_builds_agree_to_the_bit() {
        let info = info();
        let opts = ModeOptions::default();
        // A report Jacobian (3 × N) that sees every coordinate.
        let rj: Vec<f64> = (0..3 * N).map(|k| 0.3 + (k * k % 7) as f64 * 0.1).collect();
        let older = modes_of_state(&info, &state(-0.02), &rj, &[], -0.02, &opts).unwrap();
        let newer = modes_of_state(&info, &state(-0.01), &rj, &[], -0.01, &opts).unwrap();
        let history = [&newer, &older];
        let a = state(0.0);
        let base = refine_n::<N, _>(a.as_slice(), N, 0.0, &history).expect("refined (baseline)");
        let wide =
            refine_wide::<N, _>(a.as_slice(), N, 0.0, &history).expect("refined (dispatched)");
        // The same size on larger arrays (as models with n > 8 run): the
        // same operations, so the same bits.
        let roomy =
            refine_n::<16, _>(a.as_slice(), N, 0.0, &history).expect("refined (capacity 16)");
        assert_eq!(bits(&base.0), bits(&roomy.0));
        assert!(base.0.iter().any(|s| s.im != 0.0), "complex pairs expected");
        assert_eq!(bits(&base.0), bits(&wide.0));
        for (x, y) in base.1.iter().zip(&wide.1) {
            assert_eq!(bits(x), bits(y));
        }
        let (mb, rb, wb) = crate::modes::build_modes_in(
            &info,
            &a,
            true,
            &rj,
            0.0,
            &opts,
            base.0.clone(),
            base.1.clone(),
        );
        let (mw, rw, ww) =
            crate::modes::build_modes(&info, &a, true, &rj, 0.0, &opts, base.0, base.1);
        assert_eq!((rb.to_bits(), wb.to_bits()), (rw.to_bits(), ww.to_bits()));
        assert!(wb <= 1e-13, "residual {wb:e}");
        for (x, y) in mb.iter().zip(&mw) {
            assert_eq!(bits(&x.vector), bits(&y.vector));
            assert_eq!(bits(&x.displacement), bits(&y.displacement));
            assert_eq!(x.whirl, y.whirl);
        }
    }

    /// The pruned nearest search finds what a scan of all finds, from any
    /// start, with equally near eigenvalues (the first is the nearest) and
    /// repeated ones among them.
    #[test]
    fn nearest_two_matches_the_full_scan() {
        use crate::modes::{EigenPath, Mode, Modes, Whirl};
        let point = |modes: Vec<Mode>| Modes {
            spin_hz: 0.0,
            modes,
            worst_residual: 0.0,
            spectral_radius: 0.0,
            mass: Vec::new(),
            energy_whitening: Vec::new(),
            eigen_path: EigenPath::Refined,
        };
        let mode = |re: f64, im: f64| Mode {
            s: c64::new(re, im),
            re,
            im,
            freq_rot_hz: im / std::f64::consts::TAU,
            freq_hz: im / std::f64::consts::TAU,
            whirl: Whirl::Forward,
            whirl_hz: 0.0,
            nr_weight: 1.0,
            vector: Vec::new(),
            displacement: Vec::new(),
            residual: 0.0,
        };
        // Sorted by Im s, as modes are: conjugates, a real pair, equal
        // distances from the probes below, and a repeated eigenvalue.
        let modes: Vec<Mode> = [
            (-0.1, -7.0),
            (-0.2, -3.0),
            (-1.5, 0.0),
            (-0.5, 0.0),
            (0.0, 1.0),
            (-0.2, 3.0),
            (-0.2, 3.0),
            (0.2, 3.0),
            (-0.1, 7.0),
        ]
        .iter()
        .map(|&(re, im)| mode(re, im))
        .collect();
        let full = |cur: c64| {
            let (mut best, mut d1, mut d2) = (usize::MAX, f64::INFINITY, f64::INFINITY);
            for (j, md) in modes.iter().enumerate() {
                let d = (md.s - cur).norm_sqr();
                if d < d1 {
                    (d2, d1, best) = (d1, d, j);
                } else if d < d2 {
                    d2 = d;
                }
            }
            (best, d1.to_bits(), d2.to_bits())
        };
        let pt = point(modes.clone());
        let probes = [
            (-1.0, 0.0),
            (0.0, 3.0),
            (-0.2, 3.0),
            (0.0, 2.0),
            (0.0, -5.0),
            (9.0, 9.0),
        ];
        for (re, im) in probes {
            let cur = c64::new(re, im);
            for start in 0..=modes.len() + 1 {
                let (b, d1, d2) = nearest_two(&pt, cur, start);
                assert_eq!(
                    (b, d1.to_bits(), d2.to_bits()),
                    full(cur),
                    "{cur} from {start}"
                );
            }
        }
        assert_eq!(
            nearest_two(&point(Vec::new()), c64::new(0.0, 1.0), 0).0,
            usize::MAX
        );
    }

    /// Models with more than 8 coordinates are refined too (on arrays of
    /// capacity 16), to the eigenpairs computed from scratch.
    #[test]
    fn larger_models_are_refined_too() {
        let n = 10;
        let info = info_n(n);
        let opts = ModeOptions::default();
        let rj: Vec<f64> = (0..3 * n).map(|k| 0.3 + (k * k % 7) as f64 * 0.1).collect();
        let older = modes_of_state(&info, &state_n(n, -0.02), &rj, &[], -0.02, &opts).unwrap();
        let newer = modes_of_state(&info, &state_n(n, -0.01), &rj, &[], -0.01, &opts).unwrap();
        let a = state_n(n, 0.0);
        let (vals, vecs) = refine(&a, 0.0, &[&newer, &older]).expect("refined");
        let scratch = modes_of_state(&info, &a, &rj, &[], 0.0, &opts).unwrap();
        let rho = scratch.spectral_radius;
        assert_eq!(vals.len(), 2 * n);
        for (s, v) in vals.iter().zip(&vecs) {
            let near = scratch
                .modes
                .iter()
                .map(|m| (m.s - s).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(near <= 1e-12 * rho, "{s}: {near:e} from the nearest");
            assert!(crate::eigen::eigen_residual(&a, *s, v) <= 1e-14);
        }
    }
}
