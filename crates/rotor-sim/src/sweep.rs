//! The plumbing of every sweep over spin (Campbell diagrams, stability
//! scans, grid scans): modes at each equilibrium, in continuation chunks of
//! [`CHUNK`] points, serial or on rayon's pool, and the failures of single
//! points.

use crate::equilibrium::Equilibrium;
use crate::error::SimError;
use crate::model::Model;
use crate::modes::{Hint, ModeOptions, Modes, modes_with_hint};
use crate::refine::HISTORY;
use rayon::prelude::*;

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
pub(crate) fn analyze_chunk_with(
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
            Ok(eq) => modes_with_hint(model, &eq.q, eq.spin_hz, params, opts, hint),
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
