//! Instability regions over spin (docs/physics.md §5).
//!
//! A spin is unstable when some `Re s > growth_rtol · max|s|`, and above the
//! rounding of that eigenvalue too ([`rounding_bounds`]): the threshold is
//! relative to the spectral radius so that the round-off real parts of an
//! undamped (purely imaginary) spectrum do not count, and the rounding
//! bound keeps a multiple eigenvalue split by rounding (a free body's) from
//! counting.
//!
//! The regions are found in three steps.
//!
//! 1. **Scan.** `max Re s` on a uniform grid (equilibria by continuation,
//!    modes per point).
//! 2. **Collision refinement.** A region opens and closes where eigenvalues
//!    meet: two eigenvalues collide and leave the imaginary axis (flutter), or
//!    a conjugate pair meets at `s = 0` (divergence, `Im s` crossing zero in the
//!    rotating frame). Between two scan points, a pair of eigenvalues can meet
//!    only if their distances at the two ends add up to no more than their
//!    relative speed times the step. The speed is bounded from the eigenvalue
//!    motion between neighbouring scan points (times a safety factor), so an
//!    interval where no pair can meet is skipped, and one where a pair can is
//!    bisected, each half tested again, down to [`StabilityOptions::resolution_hz`].
//!    A region narrower than the scan step but wider than the resolution is
//!    therefore found whatever the step. When more than
//!    [`MAX_BRANCHES`] sub-intervals of one scan interval stay close at one
//!    level, two eigenvalues are close throughout (a persistent near-double
//!    eigenvalue, not a meeting point); that interval is reported in
//!    [`Stability::unresolved`] instead of being refined further. So is an
//!    scan interval whose only close pairs are one multiple eigenvalue at both
//!    ends (not bisected at all), and every interval left when the
//!    refinement has added [`StabilityOptions::max_refined_points`].
//! 3. **Edges.** Each edge between a stable and an unstable point is bisected
//!    down to `edge_tol_hz`, each spin continued from the nearer end of
//!    the bracket (the lower one at the midpoint) by the scan's rules of
//!    continuation, so that it lies on the scan's branch. Where the stable side is
//!    damped (`max Re s` clearly negative), the edge is the zero of
//!    `max Re s`, a root of a smooth function, so it does not depend on the
//!    detection threshold. Where it is not, the edge is first the point
//!    where the threshold is exceeded, then the zero of `max Re s` if that
//!    falls steadily below 0 on the stable side (a damped mode whose `Re s`
//!    is within the threshold of 0 at the scan points); in an undamped
//!    spectrum (`Re s = 0` up to round-off) it stays at the branch point.

use faer::c64;
use nalgebra::DMatrix;

use crate::campbell::{Parallelism, PointFailure, analyze_points, use_parallel};
use crate::equilibrium::{
    Equilibrium, EquilibriumOptions, continue_to, solve_at, solve_equilibrium_path_with,
};
use crate::error::{SimError, rad};
use crate::hungarian::hungarian;
use crate::linear::{LinearOptions, state_matrix};
use crate::model::{Matrices, Model};
use crate::modes::{ModeOptions, Modes, Whirl, modes_at};
use crate::number::Num;

/// At most this many sub-intervals of one scan interval are refined at one
/// level of the collision refinement (see the module docs).
pub const MAX_BRANCHES: usize = 8;

/// The eigenvalue speed bound used by the collision refinement is this many
/// times the largest speed seen between neighbouring scan points.
const SPEED_SAFETY: f64 = 2.0;

/// What kind of eigenvalue makes a spin unstable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InstabilityKind {
    /// A complex pair with positive real part (oscillation that grows).
    Flutter,
    /// A real positive eigenvalue (monotonic drift, in the rotating frame).
    Divergence,
}

impl std::fmt::Display for InstabilityKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            InstabilityKind::Flutter => "flutter",
            InstabilityKind::Divergence => "divergence",
        })
    }
}

/// Options of the stability analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityOptions {
    /// Scan step (Hz); the range is split into equal steps no larger than this.
    pub step_hz: f64,
    /// Edges are bisected until the bracket is at most this wide (Hz).
    pub edge_tol_hz: f64,
    /// Unstable when `max Re s > growth_rtol · max|s|`.
    pub growth_rtol: f64,
    /// Bisection steps per edge at most.
    pub max_bisections: usize,
    /// The collision refinement bisects a scan interval down to
    /// sub-intervals of this width (Hz): regions at least twice as wide are
    /// found whatever the scan step.
    pub resolution_hz: f64,
    /// The collision refinement adds at most this many points in all;
    /// intervals it would bisect beyond them are reported unresolved.
    pub max_refined_points: usize,
    /// Newton and continuation options.
    pub equilibrium: EquilibriumOptions,
    /// Modal analysis options.
    pub modes: ModeOptions,
    /// Parallel or serial scan.
    pub parallelism: Parallelism,
    /// With [`Parallelism::Auto`], the smallest scan that runs in parallel.
    pub min_parallel_points: usize,
}

impl Default for StabilityOptions {
    fn default() -> Self {
        StabilityOptions {
            step_hz: 1e-3,
            edge_tol_hz: 1e-9,
            growth_rtol: 1e-9,
            max_bisections: 200,
            resolution_hz: 1e-9,
            max_refined_points: 2000,
            equilibrium: EquilibriumOptions::default(),
            modes: ModeOptions::default(),
            parallelism: Parallelism::Auto,
            min_parallel_points: 32,
        }
    }
}

/// The stability verdict at one spin.
#[derive(Debug, Clone, PartialEq)]
pub struct Growth {
    /// Spin (Hz).
    pub spin_hz: f64,
    /// `max Re s` (1/s).
    pub max_re: f64,
    /// The threshold it is compared with: `growth_rtol · max|s|`, or the
    /// rounding of that mode's eigenvalue where it is larger (an
    /// ill-conditioned, nearly defective eigenvalue).
    pub threshold: f64,
    /// Whether `threshold` is the eigenvalue's rounding rather than
    /// `growth_rtol · max|s|`.
    pub threshold_is_rounding: bool,
    /// `max_re > threshold`.
    pub unstable: bool,
    /// Kind of the eigenvalue with the largest real part.
    pub kind: InstabilityKind,
    /// `freq_hz` of that eigenvalue (of a conjugate pair, the one sorted last).
    pub freq_hz: f64,
    /// Whirl of that mode, as the laboratory sees it: of the pair's line
    /// that carries the motion ([`Modes::lab_line`]), so never an image.
    pub whirl: Whirl,
    /// Inertial frequency of its dominant circular motion (Hz, see [`crate::modes`]).
    pub whirl_hz: f64,
}

impl Growth {
    /// The verdict on `modes`, the modes of `model` at the equilibrium
    /// `q` (spin `modes.spin_hz`, parameters `params`): unstable when some
    /// mode's `Re s` exceeds both `growth_rtol · max|s|` and the rounding
    /// of its eigenvalue ([`rounding_bounds`], from the state matrix, which
    /// is built only when some `Re s` exceeds the first); a growth rate
    /// within either is `Re s = 0` up to rounding. Fails on an empty
    /// spectrum (a model without coordinates).
    pub fn at(
        model: &dyn Model,
        q: &[f64],
        params: &[f64],
        modes: &Modes,
        opts: &StabilityOptions,
    ) -> Result<Growth, SimError> {
        let rtol = opts.growth_rtol;
        let worst = modes.max_growth().ok_or_else(|| {
            SimError::InvalidArgument(format!(
                "no modes at {} Hz: the model has no coordinates",
                modes.spin_hz
            ))
        })?;
        let floor = rtol * modes.spectral_radius;
        let candidates: Vec<usize> = (0..modes.modes.len())
            .filter(|&i| modes.modes[i].re > floor)
            .collect();
        let bounds = if candidates.is_empty() {
            Vec::new()
        } else {
            let a = state_at(model, q, params, modes.spin_hz, &opts.modes.linear)?;
            rounding_bounds(modes, &a, &candidates)
        };
        // The fastest-growing mode above its own threshold, else the
        // fastest-growing one (then within its threshold).
        let growing = candidates
            .iter()
            .zip(&bounds)
            .filter(|&(&i, &u)| modes.modes[i].re > u.max(floor))
            .max_by(|a, b| modes.modes[*a.0].re.total_cmp(&modes.modes[*b.0].re));
        let (mode, bound) = match growing {
            Some((&i, &u)) => (&modes.modes[i], u),
            None => {
                let k = candidates
                    .iter()
                    .position(|&i| std::ptr::eq(&modes.modes[i], worst));
                (worst, k.map_or(0.0, |k| bounds[k]))
            }
        };
        let threshold = floor.max(bound);
        let kind = if mode.im.abs() <= floor {
            InstabilityKind::Divergence
        } else {
            InstabilityKind::Flutter
        };
        Ok(Growth {
            spin_hz: modes.spin_hz,
            max_re: mode.re,
            threshold,
            threshold_is_rounding: bound > floor,
            unstable: mode.re > threshold,
            kind,
            freq_hz: mode.freq_hz,
            whirl: modes.lab_line(mode).whirl,
            whirl_hz: mode.whirl_hz,
        })
    }

    /// `Re s` clamped to 0 where it is below the round-off threshold
    /// `rtol · |s|`, as plots show growth rates.
    pub fn clamp(re: f64, abs_s: f64, rtol: f64) -> f64 {
        if re.abs() <= rtol * abs_s { 0.0 } else { re }
    }
}

/// The state matrix of `model` at the equilibrium `q`.
fn state_at(
    model: &dyn Model,
    q: &[f64],
    params: &[f64],
    spin_hz: f64,
    linear: &LinearOptions,
) -> Result<DMatrix<f64>, SimError> {
    let info = model.info();
    let mut mats = Matrices::zeros(info.n());
    model.matrices(q, rad(spin_hz), params, &mut mats);
    state_matrix(info, &mats, spin_hz, linear)
}

/// The relative change of each entry of the state matrix that
/// [`rounding_bounds`] takes as its rounding, per row of the matrix: a
/// generous margin over the `ε` of each entry and the `O(n ε)` backward
/// error of the eigensolver, so that a rounding split is never read as
/// growth.
const ROUNDING_PER_ROW: f64 = 100.0 * f64::EPSILON;

/// The rounding of the eigenvalues `idx` of `modes`, the eigenpairs of the
/// `2n × 2n` state matrix `a` (1/s), for a change of each entry of `A` by
/// `δ = 2n ·` `ROUNDING_PER_ROW` of itself: to first order `δ |y_i|ᵀ |A|
/// |x_i| / |y_iᵀ x_i|` (`x_i` the right eigenvector, `y_iᵀ` the row `i` of
/// `X⁻¹`, the columns of `X` the right eigenvectors), entrywise so that it
/// does not depend on the coordinates' scales; and at most `√δ · max|s|`,
/// how far such a change splits a double (defective) eigenvalue. A
/// well-conditioned eigenvalue's bound is near `δ |s|`; two that nearly
/// coalesce (a free body: `s = ±i ω_s` twice, in the rotating frame) may
/// have `Re s` of either sign up to `√δ max|s|`.
pub fn rounding_bounds(modes: &Modes, a: &DMatrix<f64>, idx: &[usize]) -> Vec<f64> {
    let dim = modes.modes.len();
    let delta = dim as f64 * ROUNDING_PER_ROW;
    let cap = delta.sqrt() * modes.spectral_radius;
    // Xᵀ, row-major: its rows are the eigenvectors.
    let mut xt: Vec<c64> = modes
        .modes
        .iter()
        .flat_map(|m| m.vector.iter().copied())
        .collect();
    let mut piv = vec![0; dim];
    if a.nrows() != dim
        || a.ncols() != dim
        || xt.len() != dim * dim
        || !crate::dense::lu_factor(dim, &mut xt, &mut piv)
    {
        return vec![cap; idx.len()];
    }
    idx.iter()
        .map(|&i| {
            // Xᵀ z = e_i: zᵀ is row i of X⁻¹, so zᵀ x_i = 1.
            let mut z = vec![c64::new(0.0, 0.0); dim];
            z[i] = c64::new(1.0, 0.0);
            crate::dense::lu_solve(dim, &xt, &piv, &mut z, 1);
            let x = &modes.modes[i].vector;
            let mut sum = 0.0;
            for (j, zj) in z.iter().enumerate() {
                let row: f64 = (0..dim).map(|k| a[(j, k)].abs() * x[k].norm()).sum();
                sum += zj.norm() * row;
            }
            let first_order = delta * sum;
            if first_order.is_nan() {
                cap
            } else {
                first_order.min(cap)
            }
        })
        .collect()
}

/// One instability region.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Lower edge (Hz): the middle of the final bisection bracket.
    pub from_hz: f64,
    /// Upper edge (Hz).
    pub to_hz: f64,
    /// Half-width of the lower edge's final bracket (Hz); 0 at a range limit.
    /// Where the region runs into failed spins that reach the range's lower
    /// end, the bracket spans from that end to the first good spin.
    pub from_err_hz: f64,
    /// Half-width of the upper edge's final bracket (Hz); 0 at a range
    /// limit. As `from_err_hz`, mirrored.
    pub to_err_hz: f64,
    /// The region starts at (and may extend below) the scanned range, whose
    /// lower end was computed.
    pub from_is_range_limit: bool,
    /// The region ends at (and may extend above) the scanned range, whose
    /// upper end was computed.
    pub to_is_range_limit: bool,
    /// Largest `max Re s` seen in the region (1/s).
    pub max_growth: f64,
    /// Spin of that largest growth (Hz).
    pub max_growth_at_hz: f64,
    /// Kind of the fastest-growing eigenvalue there.
    pub kind: InstabilityKind,
    /// `freq_hz` of the fastest-growing eigenvalue there (of a conjugate
    /// pair, the one sorted last).
    pub freq_hz: f64,
    /// Whirl of the fastest-growing mode there.
    pub whirl: Whirl,
    /// Inertial frequency of its dominant circular motion (Hz).
    pub whirl_hz: f64,
}

/// The result of [`instability_regions`].
#[derive(Debug, Clone, PartialEq)]
pub struct Stability {
    /// Instability regions, in increasing spin.
    pub regions: Vec<Region>,
    /// How they were found: scan step, refinement, threshold, bisection tolerance.
    pub method: String,
    /// The scan itself and the collision refinement's points (good points
    /// only, in increasing spin).
    pub scan: Vec<Growth>,
    /// Points added by the collision refinement.
    pub refined_points: usize,
    /// Scan intervals `(from, to)` (Hz) that the collision refinement did
    /// not resolve (two eigenvalues close throughout, a multiple eigenvalue
    /// at both ends, or its limit of points reached; see the module docs),
    /// adjacent ones joined; a region narrower than the scan step could
    /// hide there.
    pub unresolved: Vec<(f64, f64)>,
    /// Spins of the scan, the gap search and the collision refinement where
    /// the equilibrium or the modes failed: spins the search has no verdict
    /// for.
    pub failures: Vec<PointFailure>,
    /// Spins an edge bisection tried where the equilibrium did not continue
    /// (past a fold, where the branch it follows ends, or at a critical
    /// speed); the bisection steps around them, and an edge they kept from
    /// converging says so in its bracket ([`Region::from_err_hz`]).
    pub skipped: Vec<PointFailure>,
    /// Points attempted in all (scan, refinement, bisection).
    pub attempted: usize,
}

/// Parameters with some entries overridden, e.g. to switch damping off
/// (`Q = ∞`, `Γ_NR = 0` for the GGG model): `overrides` are
/// `(parameter index, value)` pairs.
pub fn undamped(params: &[f64], overrides: &[(usize, f64)]) -> Result<Vec<f64>, SimError> {
    let mut p = params.to_vec();
    for &(i, v) in overrides {
        let len = p.len();
        let slot = p.get_mut(i).ok_or_else(|| {
            SimError::InvalidArgument(format!(
                "parameter override index {i} is out of range (the model has {len} parameters)"
            ))
        })?;
        *slot = v;
    }
    Ok(p)
}

/// Equilibrium (from `start`) and stability verdict at one spin.
pub fn growth_at(
    model: &dyn Model,
    params: &[f64],
    spin_hz: f64,
    start: &[f64],
    opts: &StabilityOptions,
) -> Result<(Growth, Equilibrium), SimError> {
    let (s, eq) = sample_at(model, params, spin_hz, start, opts)?;
    Ok((s.growth, eq))
}

/// A good point of the analysis: its verdict, equilibrium and eigenvalues.
#[derive(Debug, Clone)]
struct Sample {
    growth: Growth,
    q: Vec<f64>,
    eigenvalues: Vec<c64>,
}

impl Sample {
    fn of(
        model: &dyn Model,
        params: &[f64],
        modes: &Modes,
        q: &[f64],
        opts: &StabilityOptions,
    ) -> Result<Sample, SimError> {
        Ok(Sample {
            growth: Growth::at(model, q, params, modes, opts)?,
            q: q.to_vec(),
            eigenvalues: modes.modes.iter().map(|m| m.s).collect(),
        })
    }

    fn spin(&self) -> f64 {
        self.growth.spin_hz
    }
}

fn sample_at(
    model: &dyn Model,
    params: &[f64],
    spin_hz: f64,
    start: &[f64],
    opts: &StabilityOptions,
) -> Result<(Sample, Equilibrium), SimError> {
    let eq = solve_at(
        model,
        rad(spin_hz),
        spin_hz,
        params,
        start,
        &opts.equilibrium,
    )?;
    let modes = modes_at(model, &eq, params, &opts.modes)?;
    Ok((Sample::of(model, params, &modes, &eq.q, opts)?, eq))
}

/// The eigenvalues of `b` paired with those of `a` by least total squared
/// movement: `b[pairing[i]]` is where `a[i]` went. `None` when the spectra
/// differ in size.
fn pairing(a: &[c64], b: &[c64]) -> Option<Vec<usize>> {
    let n = a.len();
    if b.len() != n {
        return None;
    }
    let cost: Vec<f64> = (0..n * n)
        .map(|k| (a[k / n] - b[k % n]).norm_sqr())
        .collect();
    Some(hungarian(&cost, n))
}

/// Each scan point's eigenvalue speeds (1/s per Hz): for each eigenvalue,
/// the larger of its movements per Hz to the previous and the next point.
fn point_speeds(scan: &[Sample]) -> Vec<Vec<f64>> {
    let mut speeds: Vec<Vec<f64>> = scan
        .iter()
        .map(|s| vec![0.0; s.eigenvalues.len()])
        .collect();
    for k in 0..scan.len().saturating_sub(1) {
        let (a, b) = (&scan[k].eigenvalues, &scan[k + 1].eigenvalues);
        let h = scan[k + 1].spin() - scan[k].spin();
        match pairing(a, b) {
            Some(p) => {
                for (i, &j) in p.iter().enumerate() {
                    let v = (a[i] - b[j]).norm() / h;
                    speeds[k][i] = speeds[k][i].max(v);
                    speeds[k + 1][j] = speeds[k + 1][j].max(v);
                }
            }
            None => {
                speeds[k].fill(f64::INFINITY);
                speeds[k + 1].fill(f64::INFINITY);
            }
        }
    }
    speeds
}

/// Eigenvalue speeds (1/s per Hz) near one scan interval: each eigenvalue
/// of its two ends with the largest speed it has in the intervals next to it.
struct Speeds(Vec<(c64, f64)>);

impl Speeds {
    /// The speed bound for an eigenvalue at `s`: that of the nearest listed
    /// eigenvalue, times the safety factor.
    fn at(&self, s: c64) -> f64 {
        let nearest = self
            .0
            .iter()
            .min_by(|x, y| (x.0 - s).norm_sqr().total_cmp(&(y.0 - s).norm_sqr()));
        SPEED_SAFETY * nearest.map_or(f64::INFINITY, |n| n.1)
    }
}

/// Smallest distance between two eigenvalues of one spectrum.
fn closest_pair(s: &[c64]) -> f64 {
    let mut d = f64::INFINITY;
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            d = d.min((s[i] - s[j]).norm());
        }
    }
    d
}

/// How far apart two eigenvalues of `s` may be and still be one multiple
/// eigenvalue split by rounding: `√δ · max|s|`, the split bound of
/// [`rounding_bounds`].
fn coincidence_tol(s: &[c64]) -> f64 {
    let radius = s.iter().fold(0.0f64, |m, z| m.max(z.norm()));
    (s.len() as f64 * ROUNDING_PER_ROW).sqrt() * radius
}

/// Whether two eigenvalues can meet between `a` and `b` and reach the
/// right half-plane there: some pair's distances at the two ends add up to
/// at most the distance `reach` their speeds let them cover together, and
/// the pair is within `reach` of `Re s = 0`. A pair that is one multiple
/// eigenvalue at both ends (apart by no more than rounding splits one,
/// [`coincidence_tol`]: a symmetry's degenerate modes, or a free body's)
/// gives [`Meeting::Coincident`] when no other pair can meet: a scan
/// interval with such a pair at both of its ends is not bisected, since
/// bisection cannot tell it from a meeting.
fn may_meet(a: &Sample, b: &Sample, speeds: &Speeds) -> Meeting {
    let dnu = b.spin() - a.spin();
    let (sa, sb) = (&a.eigenvalues, &b.eigenvalues);
    let fastest = speeds.0.iter().fold(0.0f64, |m, v| m.max(v.1)) * SPEED_SAFETY;
    // Every pair is at least as far apart as the closest one.
    if closest_pair(sa) + closest_pair(sb) > 2.0 * fastest * dnu {
        return Meeting::No;
    }
    let Some(pairing) = pairing(sa, sb) else {
        return Meeting::Maybe;
    };
    let (tol_a, tol_b) = (coincidence_tol(sa), coincidence_tol(sb));
    let n = sa.len();
    let v: Vec<f64> = sa.iter().map(|&s| speeds.at(s)).collect();
    let mut coincident = false;
    for i in 0..n {
        for j in i + 1..n {
            let reach = (v[i] + v[j]) * dnu;
            let (bi, bj) = (sb[pairing[i]], sb[pairing[j]]);
            let near_axis = sa[i].re.max(sa[j].re).max(bi.re).max(bj.re) >= -reach;
            let (da, db) = ((sa[i] - sa[j]).norm(), (bi - bj).norm());
            if !near_axis || da + db > reach {
                continue;
            }
            if da <= tol_a && db <= tol_b {
                coincident = true;
            } else {
                return Meeting::Maybe;
            }
        }
    }
    if coincident {
        Meeting::Coincident
    } else {
        Meeting::No
    }
}

/// What [`may_meet`] found for an interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Meeting {
    /// No two eigenvalues can meet there.
    No,
    /// Two can: the interval is bisected.
    Maybe,
    /// Only pairs that are one multiple eigenvalue at both ends could: a
    /// scan interval is left unresolved, not bisected.
    Coincident,
}

/// What the collision refinement of one scan interval found.
struct Refined {
    samples: Vec<Sample>,
    /// Why the interval was left unresolved, if it was.
    unresolved: Option<Unresolved>,
    attempted: usize,
}

/// Why the collision refinement left a scan interval unresolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Unresolved {
    /// More than [`MAX_BRANCHES`] sub-intervals stayed close at one level.
    CloseThroughout,
    /// A multiple eigenvalue at both ends ([`Meeting::Coincident`]).
    Multiple,
    /// The refinement's budget of points was spent.
    Budget,
}

/// Bisect the stable scan interval `[a, b]` wherever two eigenvalues may
/// meet (see the module docs), keeping every point evaluated, trying at
/// most `budget` points.
#[allow(clippy::too_many_arguments)]
fn refine_interval(
    model: &dyn Model,
    params: &[f64],
    a: &Sample,
    b: &Sample,
    speeds: &Speeds,
    opts: &StabilityOptions,
    budget: usize,
    failures: &mut Vec<PointFailure>,
) -> Refined {
    let mut out = Refined {
        samples: Vec::new(),
        unresolved: None,
        attempted: 0,
    };
    let mut level: Vec<(Sample, Sample)> = vec![(a.clone(), b.clone())];
    while !level.is_empty() {
        let close: Vec<(Sample, Sample)> = level
            .into_iter()
            .filter(|(lo, hi)| !lo.growth.unstable && !hi.growth.unstable)
            // (Inside a scan interval a pair that is one eigenvalue at both
            // ends of a sub-interval is bisected too: it may be about to
            // meet, and regions narrower than the step are found so.)
            .filter(|(lo, hi)| may_meet(lo, hi, speeds) != Meeting::No)
            .collect();
        if close.len() > MAX_BRANCHES {
            out.unresolved = Some(Unresolved::CloseThroughout);
            break;
        }
        if out.attempted + close.len() > budget {
            out.unresolved = Some(Unresolved::Budget);
            break;
        }
        let mut next = Vec::with_capacity(2 * close.len());
        for (lo, hi) in close {
            let floor = opts
                .resolution_hz
                .max(4.0 * f64::EPSILON * lo.spin().abs().max(hi.spin().abs()));
            let mid = 0.5 * (lo.spin() + hi.spin());
            if hi.spin() - lo.spin() <= floor || mid <= lo.spin() || mid >= hi.spin() {
                continue;
            }
            let start = if mid - lo.spin() <= hi.spin() - mid {
                &lo.q
            } else {
                &hi.q
            };
            out.attempted += 1;
            match sample_at(model, params, mid, start, opts) {
                Ok((m, _)) => {
                    out.samples.push(m.clone());
                    next.push((lo, m.clone()));
                    next.push((m, hi));
                }
                Err(e) => failures.push(PointFailure::new(mid, e)),
            }
        }
        level = next;
    }
    out
}

/// Gaps between good scan points at most this many scan steps wide are
/// searched ([`Search::fill_gaps`]); wider ones (a whole stretch where the
/// coordinates are singular) are left as failed.
const GAP_STEPS: usize = 8;

/// Levels of the search of a gap: `2^GAP_LEVELS − 1` spins at most.
const GAP_LEVELS: u32 = 4;

/// Probes past a threshold edge at most (in doubling steps, so from 1 nHz
/// to well past any range).
const ZERO_PROBES: usize = 64;

/// Halvings of a probe step whose equilibrium does not converge.
const PROBE_RETRIES: usize = 3;

/// The final bracket of a bisection, `lo.spin() ≤ hi.spin()`.
struct Bracket {
    lo: Sample,
    hi: Sample,
    /// Unstable verdicts seen on the way.
    seen: Vec<Growth>,
}

impl Bracket {
    /// The edge: the middle of the bracket (Hz).
    fn at(&self) -> f64 {
        0.5 * (self.lo.spin() + self.hi.spin())
    }

    /// Its uncertainty: half the bracket's width (Hz).
    fn err(&self) -> f64 {
        0.5 * (self.hi.spin() - self.lo.spin())
    }
}

/// Points walked back from an edge, through `|max Re s| ≤ threshold`, to
/// find the damped side of a zero of `max Re s`.
const EDGE_WALK: usize = 8;

/// The stable end of the bracket of the edge next to the unstable
/// `points[unstable]` on the side `step` (±1): its neighbour, or, where
/// `max Re s` is within round-off of 0 there (either sign: a scan point on
/// the edge itself), the first point farther out where it is clearly
/// negative (within [`EDGE_WALK`] points).
fn stable_end(points: &[Sample], unstable: usize, step: isize) -> usize {
    let next = |i: usize| i.checked_add_signed(step).filter(|&j| j < points.len());
    let Some(mut j) = next(unstable) else {
        return unstable;
    };
    let neighbour = j;
    for _ in 0..EDGE_WALK {
        let g = &points[j].growth;
        if g.unstable || g.max_re < -g.threshold {
            break;
        }
        match next(j) {
            Some(k) => j = k,
            None => return neighbour,
        }
    }
    let g = &points[j].growth;
    if !g.unstable && g.max_re < -g.threshold {
        j
    } else {
        neighbour
    }
}

/// Scan points whose modes are held at once: whole continuation chunks
/// ([`crate::campbell::CHUNK`]), enough of them to keep every thread busy.
const SCAN_BLOCK: usize = 64 * crate::campbell::CHUNK;

/// The most points of a stability scan, whatever the model.
pub const MAX_SCAN_POINTS: usize = 2_000_000;

/// The memory a stability scan's points may take (bytes): each is kept
/// (its equilibrium, eigenvalues and verdict, and the eigenvalue speeds of
/// the refinement) until the edges are refined.
pub const SCAN_MEMORY: usize = 3 << 29;

/// The most points of a stability scan of a model with `coordinates`
/// coordinates: [`SCAN_MEMORY`] at `512 + 128 n` bytes a point (1.2 KB
/// measured for 6 coordinates), at most [`MAX_SCAN_POINTS`].
pub fn max_scan_points(coordinates: usize) -> usize {
    (SCAN_MEMORY / (512 + 128 * coordinates)).min(MAX_SCAN_POINTS)
}

/// The number of steps of a uniform scan of `[from_hz, to_hz]` in steps of
/// at most `step_hz` of a model with `coordinates` coordinates, or an error
/// when its points exceed [`max_scan_points`].
pub fn scan_steps(
    from_hz: f64,
    to_hz: f64,
    step_hz: f64,
    coordinates: usize,
) -> Result<usize, SimError> {
    let steps = ((to_hz - from_hz) / step_hz).ceil().max(1.0);
    let max = max_scan_points(coordinates);
    if steps.is_nan() || steps >= max as f64 {
        return Err(SimError::InvalidArgument(format!(
            "a scan of {}..{} Hz in steps of {} Hz needs {} points, more than the {max} a scan \
             of {coordinates} coordinates keeps in memory (1.5 GiB); give a coarser step or a \
             narrower range",
            Num(from_hz),
            Num(to_hz),
            Num(step_hz),
            Num(steps + 1.0),
        )));
    }
    Ok(steps as usize)
}

/// The spins of a uniform scan of `[from_hz, to_hz]` in steps of at most
/// `step_hz`, both ends included.
fn scan_spins(
    from_hz: f64,
    to_hz: f64,
    step_hz: f64,
    coordinates: usize,
) -> Result<Vec<f64>, SimError> {
    let steps = scan_steps(from_hz, to_hz, step_hz, coordinates)?;
    let h = (to_hz - from_hz) / steps as f64;
    Ok((0..=steps)
        .map(|k| {
            if k == steps {
                to_hz
            } else {
                from_hz + h * k as f64
            }
        })
        .collect())
}

/// Instability regions of a model over `[from_hz, to_hz]` (see the module
/// docs), the continuation starting at `start`. For the regions of the
/// undamped model, pass [`undamped`] parameters.
pub fn instability_regions(
    model: &dyn Model,
    params: &[f64],
    from_hz: f64,
    to_hz: f64,
    start: &[f64],
    opts: &StabilityOptions,
) -> Result<Stability, SimError> {
    check_search(from_hz, to_hz, opts)?;
    let spins = scan_spins(from_hz, to_hz, opts.step_hz, model.info().n())?;
    let mut search = Search {
        model,
        params,
        opts,
        start,
        range: (from_hz, to_hz),
        failures: Vec::new(),
        skipped: Vec::new(),
        attempted: spins.len(),
    };
    let steps = spins.len() - 1;
    let h = (to_hz - from_hz) / steps as f64;
    let mut scan = search.scan(&spins, start);
    let scanned = scan.len();
    search.fill_gaps(&mut scan, h);
    let gap_points = scan.len() - scanned;
    let refined = search.refine_collisions(scan);
    let regions = search.regions(&refined.points);
    let Search {
        mut failures,
        mut skipped,
        attempted,
        ..
    } = search;
    failures.sort_by(|a, b| a.spin_hz.total_cmp(&b.spin_hz));
    skipped.sort_by(|a, b| a.spin_hz.total_cmp(&b.spin_hz));
    let mut method = format!(
        "uniform scan of max Re s over {}..{} Hz in {steps} steps of {h:e} Hz \
         (equilibria by continuation); each gap of failed scan points up to {GAP_STEPS} steps \
         wide searched at finer spins ({gap_points} point(s) added); each stable interval \
         where two eigenvalues can meet bisected down to {:e} Hz ({} point(s) added); unstable where \
         max Re s > {:e}·max|s|; each edge bisected to a bracket of {:e} Hz (or 4 ulp of the \
         spin, at most {} bisections), at the zero of max Re s where it falls below 0 on the \
         stable side; {} of {attempted} point(s) failed",
        Num(from_hz),
        Num(to_hz),
        opts.resolution_hz,
        refined.added,
        opts.growth_rtol,
        opts.edge_tol_hz,
        opts.max_bisections,
        failures.len()
    );
    if !skipped.is_empty() {
        method.push_str(&format!(
            "; the edge bisections stepped around {} spin(s) where the continued equilibrium \
             did not converge (past a fold, or at a critical speed)",
            skipped.len()
        ));
    }
    if refined.close_throughout > 0 {
        method.push_str(&format!(
            "; {} scan interval(s) with eigenvalues close throughout not resolved",
            refined.close_throughout
        ));
    }
    if refined.multiple > 0 {
        method.push_str(&format!(
            "; {} scan interval(s) with a multiple eigenvalue (apart by no more than rounding) \
             at both ends not bisected",
            refined.multiple
        ));
    }
    if refined.over_budget > 0 {
        method.push_str(&format!(
            "; the refinement stopped at its limit of {} point(s), {} scan interval(s) where two \
             eigenvalues can meet not resolved",
            opts.max_refined_points, refined.over_budget
        ));
    }
    Ok(Stability {
        regions,
        method,
        scan: refined.points.into_iter().map(|p| p.growth).collect(),
        refined_points: refined.added,
        unresolved: refined.unresolved,
        failures,
        skipped,
        attempted,
    })
}

/// The spin range and the options of a search, checked.
fn check_search(from_hz: f64, to_hz: f64, opts: &StabilityOptions) -> Result<(), SimError> {
    if !(from_hz.is_finite()
        && to_hz.is_finite()
        && from_hz < to_hz
        && (to_hz - from_hz).is_finite())
    {
        return Err(SimError::InvalidArgument(format!(
            "spin range {from_hz}..{to_hz} Hz must be finite and increasing"
        )));
    }
    if !(opts.step_hz > 0.0
        && opts.edge_tol_hz >= 0.0
        && opts.growth_rtol >= 0.0
        && opts.resolution_hz >= 0.0)
    {
        return Err(SimError::InvalidArgument(format!(
            "scan step {} Hz must be positive; edge tolerance {} Hz, resolution {} Hz and \
             growth tolerance {} non-negative",
            opts.step_hz, opts.edge_tol_hz, opts.resolution_hz, opts.growth_rtol
        )));
    }
    Ok(())
}

/// One instability search: the model and options, and the points that
/// failed and were tried so far, in its three steps (the scan, the
/// collision refinement, the regions and their edges).
struct Search<'a> {
    model: &'a dyn Model,
    params: &'a [f64],
    opts: &'a StabilityOptions,
    /// The scan's start (the model's start, or the caller's).
    start: &'a [f64],
    /// The scanned range (Hz).
    range: (f64, f64),
    failures: Vec<PointFailure>,
    /// Spins the edge bisections could not solve.
    skipped: Vec<PointFailure>,
    attempted: usize,
}

/// The scan's points with those the collision refinement added, in
/// increasing spin.
struct RefinedScan {
    points: Vec<Sample>,
    /// How many the refinement added.
    added: usize,
    /// Intervals left unresolved (adjacent ones joined).
    unresolved: Vec<(f64, f64)>,
    /// How many scan intervals were left unresolved, for each reason.
    close_throughout: usize,
    multiple: usize,
    over_budget: usize,
}

impl RefinedScan {
    /// Record the scan interval `[a, b]` as unresolved for `why`.
    fn unresolved(&mut self, a: f64, b: f64, why: Unresolved) {
        match why {
            Unresolved::CloseThroughout => self.close_throughout += 1,
            Unresolved::Multiple => self.multiple += 1,
            Unresolved::Budget => self.over_budget += 1,
        }
        match self.unresolved.last_mut() {
            Some(last) if last.1 == a => last.1 = b,
            _ => self.unresolved.push((a, b)),
        }
    }
}

impl Search<'_> {
    /// The uniform scan: the equilibrium path by continuation and the
    /// verdict at each good point (failed points are recorded).
    fn scan(&mut self, spins: &[f64], start: &[f64]) -> Vec<Sample> {
        let (model, params, opts) = (self.model, self.params, self.opts);
        let eqs = solve_equilibrium_path_with(model, params, spins, start, &opts.equilibrium);
        let parallel = use_parallel(opts.parallelism, spins.len(), opts.min_parallel_points);
        let mut scan = Vec::with_capacity(spins.len());
        // The modes (with their eigenvectors, most of a point's memory) of
        // one block at a time, each point kept only as its sample; blocks
        // of whole continuation chunks, so the modes are those of one pass.
        for (b, block) in eqs.chunks(SCAN_BLOCK).enumerate() {
            let results = analyze_points(model, params, block, &opts.modes, parallel);
            for (j, r) in results.iter().enumerate() {
                let k = b * SCAN_BLOCK + j;
                let sample = match (r, &eqs[k]) {
                    (Ok(m), Ok(eq)) => Sample::of(model, params, m, &eq.q, opts),
                    (Err(e), _) | (Ok(_), Err(e)) => Err(e.clone()),
                };
                match sample {
                    Ok(s) => scan.push(s),
                    Err(e) => self.failures.push(PointFailure::new(spins[k], e)),
                }
            }
        }
        scan
    }

    /// Points inside the gaps that failed scan points leave (a critical
    /// speed, where the equilibrium jumps, may hide a region): in each gap
    /// between two good points at most [`GAP_STEPS`] scan steps apart,
    /// spins at 1/2, then 1/4 and 3/4, … of it, [`GAP_LEVELS`] levels deep,
    /// each continued from the nearest good point as the scan's path would
    /// ([`Search::sample_from`]). The good ones join the scan, in order.
    fn fill_gaps(&mut self, scan: &mut Vec<Sample>, step_hz: f64) {
        let mut added = Vec::new();
        for pair in scan.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            let width = b.spin() - a.spin();
            if width <= 1.5 * step_hz || width > GAP_STEPS as f64 * step_hz {
                continue;
            }
            let mut known = vec![a.clone(), b.clone()];
            for level in 1..=GAP_LEVELS {
                let parts = 1usize << level;
                for j in (1..parts).step_by(2) {
                    let nu = a.spin() + width * j as f64 / parts as f64;
                    let Some(near) = known
                        .iter()
                        .min_by(|x, y| (x.spin() - nu).abs().total_cmp(&(y.spin() - nu).abs()))
                        .cloned()
                    else {
                        continue;
                    };
                    match self.sample_from(nu, &near) {
                        Ok(m) => known.push(m),
                        Err(e) => self.failures.push(PointFailure::new(nu, e)),
                    }
                }
            }
            added.extend(known.drain(2..));
        }
        if !added.is_empty() {
            scan.extend(added);
            scan.sort_by(|x, y| x.spin().total_cmp(&y.spin()));
        }
    }

    /// Each stable scan interval where two eigenvalues can meet, bisected
    /// ([`refine_interval`]).
    fn refine_collisions(&mut self, scan: Vec<Sample>) -> RefinedScan {
        let speeds_at = point_speeds(&scan);
        let mut out = RefinedScan {
            points: Vec::new(),
            added: 0,
            unresolved: Vec::new(),
            close_throughout: 0,
            multiple: 0,
            over_budget: 0,
        };
        let mut budget = self.opts.max_refined_points;
        for (k, pair) in scan.windows(2).enumerate() {
            let (a, b) = (&pair[0], &pair[1]);
            if a.growth.unstable || b.growth.unstable {
                continue;
            }
            let speeds = Speeds(
                [k, k + 1]
                    .iter()
                    .flat_map(|&j| {
                        scan[j]
                            .eigenvalues
                            .iter()
                            .copied()
                            .zip(speeds_at[j].iter().copied())
                    })
                    .collect(),
            );
            match may_meet(a, b, &speeds) {
                Meeting::No => continue,
                Meeting::Coincident => {
                    out.unresolved(a.spin(), b.spin(), Unresolved::Multiple);
                    continue;
                }
                Meeting::Maybe => {}
            }
            let (model, params, opts) = (self.model, self.params, self.opts);
            let r = refine_interval(
                model,
                params,
                a,
                b,
                &speeds,
                opts,
                budget,
                &mut self.failures,
            );
            self.attempted += r.attempted;
            budget -= r.attempted;
            out.added += r.samples.len();
            if let Some(why) = r.unresolved {
                out.unresolved(a.spin(), b.spin(), why);
            }
            out.points.extend(r.samples);
        }
        // The scan's points (moved, not copied) with the added ones.
        let added = std::mem::replace(&mut out.points, scan);
        out.points.extend(added);
        out.points.sort_by(|x, y| x.spin().total_cmp(&y.spin()));
        out
    }

    /// The regions: each run of unstable points, its edges bisected.
    fn regions(&mut self, points: &[Sample]) -> Vec<Region> {
        let mut regions = Vec::new();
        let mut k = 0;
        while k < points.len() {
            if !points[k].growth.unstable {
                k += 1;
                continue;
            }
            let first = k;
            while k + 1 < points.len() && points[k + 1].growth.unstable {
                k += 1;
            }
            regions.extend(self.region(points, first, k));
            k += 1;
        }
        regions
    }

    /// The region of the unstable run `points[first..=last]`, with its
    /// worst verdict (`None` if none was seen).
    fn region(&mut self, points: &[Sample], first: usize, last: usize) -> Option<Region> {
        let mut seen: Vec<Growth> = points[first..=last]
            .iter()
            .map(|p| p.growth.clone())
            .collect();
        let (lo, hi) = self.range;
        let (from_hz, from_err_hz, from_is_range_limit) = if first == 0 {
            open_edge(lo, points[0].spin())
        } else {
            let stable = &points[stable_end(points, first, -1)];
            let e = self.bisect(stable, &points[first]);
            let (at, err) = (e.at(), e.err());
            seen.extend(e.seen);
            (at, err, err == 0.0 && at == lo)
        };
        let (to_hz, to_err_hz, to_is_range_limit) = if last + 1 == points.len() {
            open_edge(hi, points[last].spin())
        } else {
            let stable = &points[stable_end(points, last, 1)];
            let e = self.bisect(&points[last], stable);
            let (at, err) = (e.at(), e.err());
            seen.extend(e.seen);
            (at, err, err == 0.0 && at == hi)
        };
        let peak = seen.iter().max_by(|a, b| a.max_re.total_cmp(&b.max_re))?;
        Some(Region {
            from_hz,
            to_hz,
            from_err_hz,
            to_err_hz,
            from_is_range_limit,
            to_is_range_limit,
            max_growth: peak.max_re,
            max_growth_at_hz: peak.spin_hz,
            kind: peak.kind,
            freq_hz: peak.freq_hz,
            whirl: peak.whirl,
            whirl_hz: peak.whirl_hz,
        })
    }

    /// The sample at `spin_hz`, its equilibrium continued from `from` as
    /// the scan's path would continue it (see [`continue_to`]), so that it
    /// lies on the branch of the scan's points.
    fn sample_from(&mut self, spin_hz: f64, from: &Sample) -> Result<Sample, SimError> {
        self.attempted += 1;
        let (model, params, opts) = (self.model, self.params, self.opts);
        let eq = continue_to(
            model,
            params,
            (from.spin(), &from.q),
            spin_hz,
            self.start,
            &opts.equilibrium,
        )?;
        let modes = modes_at(model, &eq, params, &opts.modes)?;
        Sample::of(model, params, &modes, &eq.q, opts)
    }

    /// [`Search::sample_from`] for an edge bisection: a failure is recorded
    /// as skipped and gives `None`.
    fn sample(&mut self, spin_hz: f64, from: &Sample) -> Option<Sample> {
        match self.sample_from(spin_hz, from) {
            Ok(m) => Some(m),
            Err(e) => {
                self.skipped.push(PointFailure::new(spin_hz, e));
                None
            }
        }
    }

    /// The edge between a stable and an unstable point, `a.spin() <
    /// b.spin()`. Where the stable one is damped it is the zero of
    /// `max Re s`. Else it is first the point where `max Re s` exceeds the
    /// threshold, and then, if `max Re s` falls steadily below 0 on the
    /// stable side of it, the zero found there
    /// ([`Search::zero_past_threshold`]).
    fn bisect(&mut self, a: &Sample, b: &Sample) -> Bracket {
        let stable_is_lo = !a.growth.unstable;
        let stable = if stable_is_lo { a } else { b };
        if stable.growth.max_re < -stable.growth.threshold {
            return self.bisect_by(a, b, |g| g.max_re > 0.0);
        }
        let at_threshold = self.bisect_by(a, b, |g| g.unstable);
        match self.zero_past_threshold(&at_threshold, stable_is_lo) {
            Some(mut zero) => {
                zero.seen.extend(at_threshold.seen);
                zero
            }
            None => at_threshold,
        }
    }

    /// Bisect `[a, b]` on `side` until the bracket is `edge_tol_hz` wide
    /// (or 4 ulp of the spin), stepping to a quarter point where the
    /// midpoint fails; stops early where those fail too.
    fn bisect_by(&mut self, a: &Sample, b: &Sample, side: impl Fn(&Growth) -> bool) -> Bracket {
        let lo_side = side(&a.growth);
        let (mut lo, mut hi) = (a.clone(), b.clone());
        let mut seen = Vec::new();
        for _ in 0..self.opts.max_bisections {
            let width = hi.spin() - lo.spin();
            let limit = self
                .opts
                .edge_tol_hz
                .max(4.0 * f64::EPSILON * lo.spin().abs().max(hi.spin().abs()));
            if width <= limit {
                break;
            }
            // The midpoint; where it fails (the equilibrium jumps at a
            // critical speed), a point a quarter of the way from either end.
            let sampled = [0.5, 0.25, 0.75].into_iter().find_map(|t| {
                let mid = lo.spin() + t * width;
                if mid <= lo.spin() || mid >= hi.spin() {
                    return None;
                }
                // Continued from the nearer end; from the lower one at the
                // midpoint, as a rotor spun up follows its branch.
                let from = if t <= 0.5 { &lo } else { &hi };
                self.sample(mid, from)
            });
            let Some(m) = sampled else {
                break;
            };
            if m.growth.unstable {
                seen.push(m.growth.clone());
            }
            if side(&m.growth) == lo_side {
                lo = m;
            } else {
                hi = m;
            }
        }
        Bracket { lo, hi, seen }
    }

    /// The zero of `max Re s` beyond an edge found at the threshold θ, when
    /// the stable side was not damped at the scan's resolution. A damped
    /// mode whose `Re s` crosses 0 with slope σ exceeds θ only θ/σ later
    /// (1.3e-5 Hz for the bundled Jeffcott rotor); where the scan point on
    /// the stable side has `|max Re s| ≤ θ` (undamped at ν_s = 0, or close
    /// to the edge) that bias would stay. So where the bracket's stable end
    /// has `0 < max Re s ≤ θ`, probe outward from it in doubling steps, no
    /// farther than the range, while `max Re s` falls; at the first
    /// negative value, bisect on its sign. Still above 0 at the range's
    /// end, the region reaches it: the edge is that end.
    /// The round-off of an undamped stretch does not fall steadily, so
    /// there the edge stays at the threshold.
    fn zero_past_threshold(&mut self, edge: &Bracket, stable_is_lo: bool) -> Option<Bracket> {
        let near = if stable_is_lo { &edge.lo } else { &edge.hi };
        if near.growth.max_re <= 0.0 {
            return None; // the zero is inside the bracket already
        }
        let (outward, limit) = if stable_is_lo {
            (-1.0, self.range.0)
        } else {
            (1.0, self.range.1)
        };
        let mut step = (edge.hi.spin() - edge.lo.spin()).max(self.opts.edge_tol_hz);
        let mut prev = near.clone();
        for _ in 0..ZERO_PROBES {
            let x = near.spin() + outward * step;
            let at_limit = (x - limit) * outward >= 0.0;
            let x = if at_limit { limit } else { x };
            // Where the equilibrium does not continue that far in one step,
            // a probe halfway back, and again.
            let back = prev.spin();
            let probe = std::iter::successors(Some(x), |&x| Some(0.5 * (x + back)))
                .take(1 + PROBE_RETRIES)
                .find_map(|x| self.sample(x, &prev))?;
            let at_limit = at_limit && probe.spin() == limit;
            step = (probe.spin() - near.spin()).abs();
            if probe.growth.unstable || probe.growth.max_re >= prev.growth.max_re {
                return None;
            }
            if probe.growth.max_re < 0.0 {
                let (lo, hi) = if stable_is_lo {
                    (probe, prev)
                } else {
                    (prev, probe)
                };
                return Some(self.bisect_by(&lo, &hi, |g| g.max_re > 0.0));
            }
            if at_limit {
                // Still above 0 at the end of the range: the region reaches it.
                return Some(Bracket {
                    lo: probe.clone(),
                    hi: probe,
                    seen: Vec::new(),
                });
            }
            prev = probe;
            step *= 2.0;
        }
        None
    }
}

/// The edge of an unstable run that reaches the outermost computed point,
/// `spin`, on the side of the range limit `limit`: the limit itself, or,
/// when the spins out to it failed, a bracket reaching to it (the
/// instability may end anywhere there). Returns `(at, half-width,
/// at the range limit)`.
fn open_edge(limit: f64, spin: f64) -> (f64, f64, bool) {
    if spin == limit {
        (spin, 0.0, true)
    } else {
        (0.5 * limit + 0.5 * spin, 0.5 * (limit - spin).abs(), false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(spin_hz: f64, max_re: f64) -> Sample {
        let threshold = 1e-9;
        Sample {
            growth: Growth {
                spin_hz,
                max_re,
                threshold,
                threshold_is_rounding: false,
                unstable: max_re > threshold,
                kind: InstabilityKind::Flutter,
                freq_hz: 1.0,
                whirl: Whirl::Forward,
                whirl_hz: 1.0,
            },
            q: Vec::new(),
            eigenvalues: Vec::new(),
        }
    }

    /// A scan point on the edge itself has `max Re s` within round-off of
    /// 0, of either sign: the bracket reaches past it to the damped point,
    /// so that the edge is the zero of `max Re s` in either case.
    #[test]
    fn a_scan_point_on_the_edge_is_walked_past_whatever_its_sign() {
        for on_edge in [7e-16, -7e-16, 0.0] {
            let points = [sample(1.2, -1e-2), sample(1.25, on_edge), sample(1.3, 1e-2)];
            assert_eq!(stable_end(&points, 2, -1), 0, "max Re s = {on_edge:e}");
        }
        // Clearly damped next to the unstable point: the neighbour.
        let points = [sample(1.2, -2e-2), sample(1.25, -1e-2), sample(1.3, 1e-2)];
        assert_eq!(stable_end(&points, 2, -1), 1);
        // Undamped on the stable side (Re s = 0 throughout): the neighbour.
        let points: Vec<Sample> = (0..12)
            .map(|k| sample(k as f64, if k == 11 { 1e-2 } else { -1e-16 }))
            .collect();
        assert_eq!(stable_end(&points, 11, -1), 10);
    }
}
