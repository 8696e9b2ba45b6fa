//! Instability regions over spin (MODEL.md §5).
//!
//! A spin is unstable when `max Re s > growth_rtol · max|s|`: the threshold is
//! relative to the spectral radius so that the round-off real parts of an
//! undamped (purely imaginary) spectrum do not count. The regions are found by
//! a uniform scan of `max Re s` (equilibria by continuation, modes per point)
//! followed by bisection of each edge between consecutive scan points down to
//! `edge_tol_hz` (or the round-off of the spin itself). Regions narrower than
//! the scan step can be missed; the [`Stability::method`] string states the
//! step used.

use crate::campbell::{Parallelism, PointFailure, analyze_points, use_parallel};
use crate::equilibrium::{Equilibrium, EquilibriumOptions, solve_at, solve_equilibrium_path_with};
use crate::error::{SimError, rad};
use crate::model::Model;
use crate::modes::{ModeOptions, Modes, Whirl, modes_at};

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
    /// The threshold `growth_rtol · max|s|` it is compared with.
    pub threshold: f64,
    /// `max_re > threshold`.
    pub unstable: bool,
    /// Kind of the eigenvalue with the largest real part.
    pub kind: InstabilityKind,
    /// `freq_hz` of that eigenvalue (of a conjugate pair, the one sorted last).
    pub freq_hz: f64,
    /// Whirl of that mode.
    pub whirl: Whirl,
    /// Inertial frequency of its dominant circular motion (Hz, see [`crate::modes`]).
    pub whirl_hz: f64,
}

impl Growth {
    fn of(modes: &Modes, rtol: f64) -> Growth {
        let worst = modes.max_growth().expect("at least one mode");
        let threshold = rtol * modes.spectral_radius;
        let kind = if worst.im.abs() <= rtol * modes.spectral_radius {
            InstabilityKind::Divergence
        } else {
            InstabilityKind::Flutter
        };
        Growth {
            spin_hz: modes.spin_hz,
            max_re: worst.re,
            threshold,
            unstable: worst.re > threshold,
            kind,
            freq_hz: worst.freq_hz,
            whirl: worst.whirl,
            whirl_hz: worst.whirl_hz,
        }
    }
}

/// One instability region.
///
/// Its edges are where `max Re s` crosses the threshold `growth_rtol · max|s|`;
/// where damping makes `Re s` cross zero with slope `dRe/dν`, that lies
/// `threshold / slope` (typically 10⁻⁸–10⁻⁷ Hz) inside the zero crossing.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Lower edge (Hz): the middle of the final bisection bracket.
    pub from_hz: f64,
    /// Upper edge (Hz).
    pub to_hz: f64,
    /// Half-width of the lower edge's final bracket (Hz); 0 at a range limit.
    pub from_err_hz: f64,
    /// Half-width of the upper edge's final bracket (Hz); 0 at a range limit.
    pub to_err_hz: f64,
    /// The region starts at (and may extend below) the scanned range.
    pub from_is_range_limit: bool,
    /// The region ends at (and may extend above) the scanned range.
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
    /// How they were found: scan step, threshold, bisection tolerance.
    pub method: String,
    /// The scan itself (good points only).
    pub scan: Vec<Growth>,
    /// Spins where the equilibrium or the modes failed (scan and bisection).
    pub failures: Vec<PointFailure>,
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
    let eq = solve_at(
        model,
        rad(spin_hz),
        spin_hz,
        params,
        start,
        &opts.equilibrium,
    )?;
    let modes = modes_at(model, &eq, params, &opts.modes)?;
    Ok((Growth::of(&modes, opts.growth_rtol), eq))
}

struct Edge {
    at: f64,
    err: f64,
    /// Unstable-side verdicts seen during the bisection.
    seen: Vec<Growth>,
}

/// Bisect between a stable and an unstable point. `a` and `b` are
/// (spin, unstable, equilibrium) with `a.0 < b.0` and different verdicts.
fn bisect(
    model: &dyn Model,
    params: &[f64],
    a: (f64, bool, &[f64]),
    b: (f64, bool, &[f64]),
    opts: &StabilityOptions,
    failures: &mut Vec<PointFailure>,
) -> Edge {
    let (mut lo, lo_unstable, q_lo) = a;
    let (mut hi, _, q_hi) = b;
    let mut q_lo = q_lo.to_vec();
    let mut q_hi = q_hi.to_vec();
    let mut seen = Vec::new();
    for _ in 0..opts.max_bisections {
        let limit = opts
            .edge_tol_hz
            .max(4.0 * f64::EPSILON * lo.abs().max(hi.abs()));
        if hi - lo <= limit {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let start = if mid - lo <= hi - mid { &q_lo } else { &q_hi };
        match growth_at(model, params, mid, start, opts) {
            Ok((g, eq)) => {
                if g.unstable {
                    seen.push(g.clone());
                }
                if g.unstable == lo_unstable {
                    lo = mid;
                    q_lo = eq.q;
                } else {
                    hi = mid;
                    q_hi = eq.q;
                }
            }
            Err(e) => {
                failures.push(PointFailure::new(mid, e));
                break;
            }
        }
    }
    Edge {
        at: 0.5 * (lo + hi),
        err: 0.5 * (hi - lo),
        seen,
    }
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
    if !(from_hz.is_finite() && to_hz.is_finite() && from_hz < to_hz) {
        return Err(SimError::InvalidArgument(format!(
            "spin range {from_hz}..{to_hz} Hz must be finite and increasing"
        )));
    }
    if !(opts.step_hz > 0.0 && opts.edge_tol_hz >= 0.0 && opts.growth_rtol >= 0.0) {
        return Err(SimError::InvalidArgument(format!(
            "scan step {} Hz must be positive, edge tolerance {} Hz and growth tolerance {} \
             non-negative",
            opts.step_hz, opts.edge_tol_hz, opts.growth_rtol
        )));
    }
    let steps = ((to_hz - from_hz) / opts.step_hz).ceil().max(1.0);
    if steps > 1e8 {
        return Err(SimError::InvalidArgument(format!(
            "scan of {from_hz}..{to_hz} Hz in steps of {} Hz needs {steps} points; \
             use a coarser step",
            opts.step_hz
        )));
    }
    let steps = steps as usize;
    let h = (to_hz - from_hz) / steps as f64;
    let spins: Vec<f64> = (0..=steps)
        .map(|k| {
            if k == steps {
                to_hz
            } else {
                from_hz + h * k as f64
            }
        })
        .collect();
    let eqs = solve_equilibrium_path_with(model, params, &spins, start, &opts.equilibrium);
    let parallel = use_parallel(opts.parallelism, spins.len(), opts.min_parallel_points);
    let results = analyze_points(model, params, &eqs, &opts.modes, parallel);

    let mut failures = Vec::new();
    // Good scan points: (growth, equilibrium).
    let mut good: Vec<(Growth, &Equilibrium)> = Vec::new();
    for (k, r) in results.iter().enumerate() {
        match (r, &eqs[k]) {
            (Ok(m), Ok(eq)) => good.push((Growth::of(m, opts.growth_rtol), eq)),
            (Err(e), _) | (Ok(_), Err(e)) => failures.push(PointFailure::new(spins[k], e.clone())),
        }
    }

    let mut regions = Vec::new();
    let mut k = 0;
    while k < good.len() {
        if !good[k].0.unstable {
            k += 1;
            continue;
        }
        let first = k;
        while k + 1 < good.len() && good[k + 1].0.unstable {
            k += 1;
        }
        let last = k;
        let mut seen: Vec<Growth> = good[first..=last].iter().map(|g| g.0.clone()).collect();
        let (from_hz_e, from_err, from_lim) = if first == 0 {
            (good[0].0.spin_hz, 0.0, true)
        } else {
            let (ga, ea) = &good[first - 1];
            let (gb, eb) = &good[first];
            let e = bisect(
                model,
                params,
                (ga.spin_hz, false, &ea.q),
                (gb.spin_hz, true, &eb.q),
                opts,
                &mut failures,
            );
            seen.extend(e.seen);
            (e.at, e.err, false)
        };
        let (to_hz_e, to_err, to_lim) = if last + 1 == good.len() {
            (good[last].0.spin_hz, 0.0, true)
        } else {
            let (ga, ea) = &good[last];
            let (gb, eb) = &good[last + 1];
            let e = bisect(
                model,
                params,
                (ga.spin_hz, true, &ea.q),
                (gb.spin_hz, false, &eb.q),
                opts,
                &mut failures,
            );
            seen.extend(e.seen);
            (e.at, e.err, false)
        };
        let peak = seen
            .iter()
            .max_by(|a, b| a.max_re.total_cmp(&b.max_re))
            .expect("a region has an unstable point");
        regions.push(Region {
            from_hz: from_hz_e,
            to_hz: to_hz_e,
            from_err_hz: from_err,
            to_err_hz: to_err,
            from_is_range_limit: from_lim,
            to_is_range_limit: to_lim,
            max_growth: peak.max_re,
            max_growth_at_hz: peak.spin_hz,
            kind: peak.kind,
            freq_hz: peak.freq_hz,
            whirl: peak.whirl,
            whirl_hz: peak.whirl_hz,
        });
        k += 1;
    }
    failures.sort_by(|a, b| a.spin_hz.total_cmp(&b.spin_hz));
    let method = format!(
        "uniform scan of max Re s over {from_hz}..{to_hz} Hz in {steps} steps of {h:e} Hz \
         (equilibria by continuation); unstable where max Re s > {:e}·max|s|; each edge \
         bisected to a bracket of {:e} Hz (or 4 ulp of the spin, at most {} bisections); \
         regions narrower than the scan step can be missed; {} point(s) failed",
        opts.growth_rtol,
        opts.edge_tol_hz,
        opts.max_bisections,
        failures.len()
    );
    Ok(Stability {
        regions,
        method,
        scan: good.into_iter().map(|g| g.0).collect(),
        failures,
    })
}
