//! Campbell diagrams: modes over a spin sweep, tracked mode by mode.
//!
//! 1. Equilibria sequentially by continuation
//!    ([`crate::equilibrium::solve_equilibrium_path_with`]).
//! 2. Matrices and eigenpairs per point, in chunks of [`CHUNK`] points (in
//!    parallel with rayon when the sweep is large enough to pay for it):
//!    within a chunk, each point's eigenpairs are refined from the previous
//!    point's by Newton's method ([`crate::refine`], for models of up to
//!    [`crate::refine::MAX_N`] coordinates), with the QR path where that is
//!    declined.
//! 3. Sequential tracking ([`crate::tracking`]): each output column follows
//!    one mode through crossings and veerings. A serial sweep tracks each
//!    point right after analysing it and keeps only the last few points'
//!    modes (the continuation's history), a parallel one tracks after all
//!    chunks: the same points in the same order, the same result.

use crate::equilibrium::{Equilibrium, EquilibriumOptions, solve_equilibrium_path_with};
use crate::error::SimError;
use crate::model::Model;
use crate::modes::{ModeOptions, Modes};
pub use crate::sweep::{CHUNK, Parallelism, PointFailure};
use crate::sweep::{analyze_chunk_with, analyze_points_with, use_parallel};
use crate::tracking::Tracker;

pub use crate::tracking::{TrackedMode, TrackingMetric};

/// Options of a Campbell sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct CampbellOptions {
    /// Newton and continuation options.
    pub equilibrium: EquilibriumOptions,
    /// Modal analysis options.
    pub modes: ModeOptions,
    /// Parallel or serial per-point analysis.
    pub parallelism: Parallelism,
    /// With [`Parallelism::Auto`], the smallest sweep that runs in parallel.
    pub min_parallel_points: usize,
    /// Weight `w` of the eigenvalue-distance term of the tracking cost.
    pub eigenvalue_weight: f64,
    /// What the MAC of the tracking compares.
    pub metric: TrackingMetric,
}

impl Default for CampbellOptions {
    fn default() -> Self {
        CampbellOptions {
            equilibrium: EquilibriumOptions::default(),
            modes: ModeOptions::default(),
            parallelism: Parallelism::Auto,
            min_parallel_points: 32,
            eigenvalue_weight: 1.0,
            metric: TrackingMetric::Auto,
        }
    }
}

/// A Campbell diagram.
#[derive(Debug, Clone, PartialEq)]
pub struct Campbell {
    /// Spins of the sweep (Hz).
    pub spins_hz: Vec<f64>,
    /// 2n tracked modes, ordered by `freq_hz` at the first good point.
    pub modes: Vec<TrackedMode>,
    /// Equilibrium per spin (`None` where it failed).
    pub equilibria: Vec<Option<Equilibrium>>,
    /// Spins where the equilibrium or the modal analysis failed.
    pub failures: Vec<PointFailure>,
}

/// Campbell diagram over `spins_hz` (Hz), starting the continuation at `start`
/// (e.g. `model.info().initial_guess`). Failures at single spins are listed
/// in [`Campbell::failures`] and the sweep goes on.
pub fn campbell(
    model: &dyn Model,
    params: &[f64],
    spins_hz: &[f64],
    start: &[f64],
    opts: &CampbellOptions,
) -> Campbell {
    campbell_with_progress(model, params, spins_hz, start, opts, &|| {})
}

/// [`campbell`], calling `on_point` after the modal analysis of each spin
/// (from any thread of the pool; for progress bars).
pub fn campbell_with_progress(
    model: &dyn Model,
    params: &[f64],
    spins_hz: &[f64],
    start: &[f64],
    opts: &CampbellOptions,
    on_point: &(dyn Fn() + Sync),
) -> Campbell {
    let eqs = solve_equilibrium_path_with(model, params, spins_hz, start, &opts.equilibrium);
    let parallel = use_parallel(opts.parallelism, spins_hz.len(), opts.min_parallel_points);
    // Tracking takes the points in order; a serial sweep feeds it each point
    // right after its analysis, while its modes are in cache. Same points,
    // same order: the same result either way.
    let mut tracker = Tracker::new(spins_hz.len(), opts.eigenvalue_weight, opts.metric);
    tracker.label_cylinders(crate::naming::cylinder_offsets(model.info()));
    let mut failures = Vec::new();
    let mut done = 0;
    let mut feed = |r: &Result<Modes, SimError>| {
        match r {
            Ok(m) => tracker.push(done, spins_hz[done], m),
            Err(e) => failures.push(PointFailure::new(spins_hz[done], e.clone())),
        }
        done += 1;
    };
    if parallel {
        let results = analyze_points_with(model, params, &eqs, &opts.modes, true, on_point);
        results.iter().for_each(&mut feed);
    } else {
        // Each point tracked as soon as it is analysed.
        for chunk in eqs.chunks(CHUNK) {
            analyze_chunk_with(model, params, chunk, &opts.modes, on_point, &mut feed, None);
        }
    }
    let modes = tracker.finish();
    Campbell {
        spins_hz: spins_hz.to_vec(),
        modes,
        equilibria: eqs.into_iter().map(Result::ok).collect(),
        failures,
    }
}

/// [`campbell`] on the calling thread only (for benchmarking).
pub fn campbell_serial(
    model: &dyn Model,
    params: &[f64],
    spins_hz: &[f64],
    start: &[f64],
    opts: &CampbellOptions,
) -> Campbell {
    let opts = CampbellOptions {
        parallelism: Parallelism::Serial,
        ..opts.clone()
    };
    campbell(model, params, spins_hz, start, &opts)
}
