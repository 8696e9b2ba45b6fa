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

use rayon::prelude::*;

use crate::equilibrium::{Equilibrium, EquilibriumOptions, solve_equilibrium_path_with};
use crate::error::SimError;
use crate::model::Model;
use crate::modes::{Hint, ModeOptions, Modes, modes_from};
use crate::refine::HISTORY;
use crate::tracking::Tracker;
pub use crate::tracking::{TrackedMode, TrackingMetric};

/// Whether the per-point analyses of a sweep run on rayon's thread pool.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parallelism {
    /// In parallel when there are at least `min_parallel_points` points and
    /// more than one thread.
    Auto,
    /// Always on the calling thread (for benchmarks and reproducible timing).
    Serial,
    /// Always on rayon's pool.
    Parallel,
}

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

/// A spin at which an analysis failed, while the rest of the sweep went on.
#[derive(Debug, Clone, PartialEq)]
pub struct PointFailure {
    /// Spin (Hz).
    pub spin_hz: f64,
    /// The error, rendered.
    pub message: String,
    /// The error itself.
    pub error: SimError,
}

impl PointFailure {
    pub(crate) fn new(spin_hz: f64, error: SimError) -> Self {
        PointFailure {
            spin_hz,
            message: error.to_string(),
            error,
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

/// Whether a sweep of `points` runs in parallel.
pub(crate) fn use_parallel(p: Parallelism, points: usize, min_points: usize) -> bool {
    match p {
        Parallelism::Serial => false,
        Parallelism::Parallel => true,
        Parallelism::Auto => points >= min_points && rayon::current_num_threads() > 1,
    }
}

/// Modes at each equilibrium of a sweep (errors of the equilibria pass through).
pub(crate) fn analyze_points(
    model: &dyn Model,
    params: &[f64],
    eqs: &[Result<Equilibrium, SimError>],
    opts: &ModeOptions,
    parallel: bool,
) -> Vec<Result<Modes, SimError>> {
    analyze_points_with(model, params, eqs, opts, parallel, &|| {})
}

/// Points per continuation chunk of a sweep's modal analysis: within a chunk
/// each point's eigenpairs are refined from the previous point's
/// ([`crate::refine`]); each chunk starts from scratch. The chunks are the
/// same whether they run in parallel or not, so serial and parallel sweeps
/// give identical results.
pub const CHUNK: usize = 128;

/// [`analyze_points`], calling `on_point` once per analysed point (from any thread).
pub(crate) fn analyze_points_with(
    model: &dyn Model,
    params: &[f64],
    eqs: &[Result<Equilibrium, SimError>],
    opts: &ModeOptions,
    parallel: bool,
    on_point: &(dyn Fn() + Sync),
) -> Vec<Result<Modes, SimError>> {
    let chunk = |eqs| analyze_chunk(model, params, eqs, opts, on_point);
    if parallel {
        eqs.par_chunks(CHUNK).flat_map_iter(chunk).collect()
    } else {
        eqs.chunks(CHUNK).flat_map(chunk).collect()
    }
}

/// A placeholder for unused history slots.
static EMPTY: Modes = Modes {
    spin_hz: 0.0,
    modes: Vec::new(),
    worst_residual: 0.0,
    spectral_radius: 0.0,
    mass: Vec::new(),
    energy_whitening: Vec::new(),
    eigen_path: crate::modes::EigenPath::Refined,
};

/// The modes of one chunk of [`analyze_points_with`], each point continued
/// from the ones before it in the chunk.
fn analyze_chunk(
    model: &dyn Model,
    params: &[f64],
    eqs: &[Result<Equilibrium, SimError>],
    opts: &ModeOptions,
    on_point: &(dyn Fn() + Sync),
) -> Vec<Result<Modes, SimError>> {
    let mut out = Vec::with_capacity(eqs.len());
    analyze_chunk_with(
        model,
        params,
        eqs,
        opts,
        on_point,
        &mut |_| {},
        Some(&mut out),
    );
    out
}

/// [`analyze_chunk`], handing each point's result to `visit` as soon as it
/// is computed, and to `keep` (in order) once the continuation no longer
/// needs it; without `keep` it is dropped then, its vector buffers kept for
/// the next points ([`crate::modes::recycle`]). So a serial sweep that
/// tracks in `visit` holds only the last few points' modes, in cache.
fn analyze_chunk_with(
    model: &dyn Model,
    params: &[f64],
    eqs: &[Result<Equilibrium, SimError>],
    opts: &ModeOptions,
    on_point: &(dyn Fn() + Sync),
    visit: &mut dyn FnMut(&Result<Modes, SimError>),
    mut keep: Option<&mut Vec<Result<Modes, SimError>>>,
) {
    // The last HISTORY results, oldest first (the continuation's history).
    let mut recent: std::collections::VecDeque<Result<Modes, SimError>> =
        std::collections::VecDeque::with_capacity(HISTORY + 1);
    // The chunk's metric: the first energy whitening it computes.
    let mut whitening: Option<Vec<f64>> = None;
    for eq in eqs {
        let mut history: [&Modes; HISTORY] = [&EMPTY; HISTORY];
        let mut len = 0;
        for m in recent.iter().rev().map_while(|r| r.as_ref().ok()) {
            history[len] = m;
            len += 1;
        }
        let history = &history[..len];
        let hint = (!history.is_empty()).then_some(Hint {
            history,
            whitening: whitening.as_deref(),
        });
        let r = match eq {
            Ok(eq) => modes_from(model, &eq.q, eq.spin_hz, params, opts, hint),
            Err(e) => Err(e.clone()),
        };
        if let (None, Ok(m)) = (&whitening, &r) {
            if !m.energy_whitening.is_empty() {
                whitening = Some(m.energy_whitening.clone());
            }
        }
        on_point();
        visit(&r);
        if recent.len() == HISTORY {
            match (keep.as_deref_mut(), recent.pop_front()) {
                (Some(k), Some(old)) => k.push(old),
                (None, Some(Ok(old))) => crate::modes::recycle(old),
                _ => {}
            }
        }
        recent.push_back(r);
    }
    if let Some(k) = keep {
        k.extend(recent);
    }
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
