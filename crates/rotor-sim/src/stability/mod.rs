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

mod collision;
mod edges;
mod scan;
mod search;

pub use collision::MAX_BRANCHES;
pub use scan::{MAX_SCAN_POINTS, SCAN_MEMORY, max_scan_points, scan_steps};
pub use search::instability_regions;

use faer::c64;
use nalgebra::DMatrix;

use crate::equilibrium::{Equilibrium, EquilibriumOptions};
use crate::error::SimError;
use crate::linear::{LinearOptions, state_matrix};
use crate::model::{Matrices, Model};
use crate::modes::{ModeOptions, Modes, Whirl};
use crate::omega_of_hz;
use crate::sweep::{Parallelism, PointFailure};
use search::sample_at;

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
    model.matrices(q, omega_of_hz(spin_hz), params, &mut mats);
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

#[cfg(test)]
mod tests {
    use super::edges::stable_end;
    use super::search::Sample;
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
