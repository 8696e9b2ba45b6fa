//! Parameter scans: an analysis evaluated over a cartesian grid of
//! parameter values, in parallel, in slices that any machine can compute
//! on its own.
//!
//! * A [`Grid`] is the cartesian product of its axes, flattened with the
//!   last axis fastest: point `i` has a fixed place whatever computes it.
//! * Points are evaluated in [`BLOCK`]s of consecutive indices. The first
//!   point of a block, and the first of each line of the last axis, starts
//!   its equilibrium search from the model's start (as `rotor modes`
//!   does); each other point starts from its neighbour's equilibrium
//!   (continuation), falling back to the model's start if that fails. Blocks are independent, so a result does not
//!   depend on how the grid is split over threads or shards.
//! * [`Grid::shard`] gives shard `k` of `n` (1-based) a contiguous run of
//!   whole blocks.

use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::cmrr::{CmrrSetup, cmrr_at};
use crate::modes::{Hint, ModeOptions, Modes, modes_with_hint};
use crate::number::Num;
use crate::stability::{StabilityOptions, instability_regions};
use crate::{EquilibriumOptions, Model, Parallelism, SimError, omega_of_hz, solve_equilibrium};

/// Previous points whose modes a point's eigenpairs continue from. The
/// refinement's predictor extrapolates in spin, and a scan's points share
/// one spin, so only the newest is used.
const SCAN_HISTORY: usize = 1;

/// Points per continuation block (see the module docs).
pub const BLOCK: usize = 64;

/// One axis of a grid: a parameter and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter's index in the model.
    pub param: usize,
    /// The parameter's name.
    pub name: String,
    /// Its values along the axis.
    pub values: Vec<f64>,
}

impl Axis {
    /// `count` values from `from` to `to`, both included, equally spaced
    /// (`log`: equally spaced in log, both ends of one sign and non-zero).
    pub fn range(
        param: usize,
        name: &str,
        from: f64,
        to: f64,
        count: usize,
        log: bool,
    ) -> Result<Axis, SimError> {
        let bad = |why: &str| {
            Err(SimError::InvalidArgument(format!(
                "{name}={}:{}:{count}: {why}",
                Num(from),
                Num(to)
            )))
        };
        if !(from.is_finite() && to.is_finite()) {
            return bad("the ends must be finite");
        }
        if count == 0 || (count == 1 && from != to) {
            return bad("give at least 2 values (or 1 with equal ends)");
        }
        // (Signs compared as signs: the product of two tiny ends, 1e-320 and
        // 1e-10, underflows to 0.)
        if log && (from == 0.0 || to == 0.0 || from.is_sign_negative() != to.is_sign_negative()) {
            return bad("a logarithmic axis needs ends of one sign, not zero");
        }
        if !log && !(to - from).is_finite() {
            return bad(
                "the span TO − FROM is larger than the largest number (about 1.8e308), so the \
                 values between cannot be spaced; give ends closer together",
            );
        }
        let at = |k: usize| -> f64 {
            if k + 1 == count {
                return to;
            }
            let t = k as f64 / (count - 1).max(1) as f64;
            if log {
                from.signum() * (from.abs().ln() + t * (to.abs().ln() - from.abs().ln())).exp()
            } else {
                from + t * (to - from)
            }
        };
        Ok(Axis {
            param,
            name: name.to_string(),
            values: (0..count).map(at).collect(),
        })
    }
}

/// A cartesian grid of parameter values.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The axes, in order; the last varies fastest.
    pub axes: Vec<Axis>,
}

impl Grid {
    /// Number of points (`None` if it overflows).
    pub fn len(&self) -> Option<usize> {
        self.axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
    }

    /// Whether the grid has no point.
    pub fn is_empty(&self) -> bool {
        self.len() == Some(0)
    }

    /// The axis values of point `index` (one per axis).
    pub fn point(&self, index: usize) -> Vec<f64> {
        let mut rest = index;
        let mut out = vec![0.0; self.axes.len()];
        for (k, a) in self.axes.iter().enumerate().rev() {
            out[k] = a.values[rest % a.values.len()];
            rest /= a.values.len();
        }
        out
    }

    /// The indices of shard `k` of `n` (1-based): whole blocks, split as
    /// evenly as blocks allow.
    pub fn shard(&self, k: usize, n: usize) -> Result<Range<usize>, SimError> {
        let len = self.len().ok_or_else(|| {
            SimError::InvalidArgument("the grid has more points than fit in memory".into())
        })?;
        if n == 0 || k == 0 || k > n {
            return Err(SimError::InvalidArgument(format!(
                "shard {k}/{n}: K must be 1…N"
            )));
        }
        let blocks = len.div_ceil(BLOCK);
        if n > blocks {
            return Err(SimError::InvalidArgument(format!(
                "shard {k}/{n}: the grid's {len} point{} make{} {blocks} block{} of {BLOCK}, \
                 so N can be at most {blocks}",
                if len == 1 { "" } else { "s" },
                if len == 1 { "s" } else { "" },
                if blocks == 1 { "" } else { "s" }
            )));
        }
        // (u128: blocks · j cannot overflow.)
        let edge = |j: usize| ((blocks as u128 * j as u128 / n as u128) as usize * BLOCK).min(len);
        Ok(edge(k - 1)..edge(k))
    }
}

/// What to compute at each grid point.
#[derive(Debug, Clone)]
pub enum Analysis {
    /// The modes at a spin: the signed non-rotating frequencies, ascending,
    /// and their growth rates.
    Modes {
        /// Spin ν_s (Hz).
        spin_hz: f64,
    },
    /// The instability regions over a spin range: how many, the widest,
    /// and the largest growth rate.
    Instability {
        /// Lower end (Hz).
        from_hz: f64,
        /// Upper end (Hz).
        to_hz: f64,
        /// Scan step (Hz).
        step_hz: f64,
    },
    /// The common-mode rejection at a spin.
    Cmrr {
        /// Spin ν_s (Hz).
        spin_hz: f64,
        /// The inputs and outputs compared.
        setup: CmrrSetup,
    },
    /// Each vector report's distance from the spin axis at equilibrium.
    Selfcenter {
        /// Spin ν_s (Hz).
        spin_hz: f64,
        /// The vector reports: name and offset in the flat report output.
        vectors: Vec<(String, usize)>,
    },
}

impl Analysis {
    /// The names of the values one point gives, for a model of `n`
    /// coordinates.
    pub fn columns(&self, n: usize) -> Vec<String> {
        match self {
            Analysis::Modes { .. } => (1..=2 * n)
                .map(|k| format!("nu_{k}"))
                .chain((1..=2 * n).map(|k| format!("re_{k}")))
                .collect(),
            Analysis::Instability { .. } => [
                "regions",
                "widest_from_hz",
                "widest_to_hz",
                "max_growth",
                "max_growth_at_hz",
            ]
            .map(String::from)
            .to_vec(),
            Analysis::Cmrr { .. } => vec!["cmrr".into()],
            Analysis::Selfcenter { vectors, .. } => vectors
                .iter()
                .map(|(name, _)| format!("dist_{name}"))
                .collect(),
        }
    }
}

/// One grid point's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The point's index in the grid.
    pub index: usize,
    /// The analysis's values ([`Analysis::columns`]); empty on failure.
    pub values: Vec<f64>,
    /// `None` if the point was computed, else why it failed, in words.
    pub failure: Option<String>,
    /// For a point computed from incomplete data (an instability search
    /// where some spins of the range failed), what is missing, in words.
    pub incomplete: Option<String>,
}

/// Evaluate `analysis` at the grid points `range` (any run of indices), the
/// other parameters at `base`, on up to `threads` threads, calling
/// `progress` with the number of points done so far. The outcomes are in
/// index order.
pub fn scan(
    model: &dyn Model,
    base: &[f64],
    grid: &Grid,
    analysis: &Analysis,
    range: Range<usize>,
    threads: usize,
    progress: &(dyn Fn(usize) + Sync),
) -> Vec<Outcome> {
    // Whole blocks of the global grid, so that continuation restarts at the
    // same points however the range is cut.
    let mut blocks: Vec<Range<usize>> = Vec::new();
    let mut i = range.start;
    while i < range.end {
        let end = ((i / BLOCK + 1) * BLOCK).min(range.end);
        blocks.push(i..end);
        i = end;
    }
    let done = AtomicUsize::new(0);
    // A line of the last axis: its first point has no neighbour before it.
    let line = grid.axes.last().map_or(1, |a| a.values.len().max(1));
    let run_block = |block: &Range<usize>| -> Vec<Outcome> {
        let mut prev: Option<Carry> = None;
        let rows: Vec<Outcome> = block
            .clone()
            .map(|index| {
                let start = if index % line == 0 { None } else { prev.take() };
                let (row, carry) = point(model, base, grid, analysis, index, start);
                prev = carry;
                row
            })
            .collect();
        progress(done.fetch_add(block.len(), Ordering::Relaxed) + block.len());
        rows
    };
    let pool = (threads > 1)
        .then(|| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .ok()
        })
        .flatten();
    let per_block: Vec<Vec<Outcome>> = match pool {
        Some(pool) => pool.install(|| blocks.par_iter().map(run_block).collect()),
        None => blocks.iter().map(run_block).collect(),
    };
    per_block.into_iter().flatten().collect()
}

/// What a point hands to the next point of its block: its equilibrium (the
/// next Newton start), the modes of the last points, newest first (the next
/// eigenpairs' start and predictor), and the energy whitening of the
/// block's first point (the metric they are continued in).
struct Carry {
    q: Vec<f64>,
    modes: Vec<Modes>,
    whitening: Vec<f64>,
}

/// One point: its outcome, and what the next point continues from.
fn point(
    model: &dyn Model,
    base: &[f64],
    grid: &Grid,
    analysis: &Analysis,
    index: usize,
    start: Option<Carry>,
) -> (Outcome, Option<Carry>) {
    let mut p = base.to_vec();
    for (axis, v) in grid.axes.iter().zip(grid.point(index)) {
        p[axis.param] = v;
    }
    let result = evaluate(model, &p, analysis, start);
    match result {
        Ok(Evaluated {
            values,
            incomplete,
            carry,
        }) => (
            Outcome {
                index,
                values,
                failure: None,
                incomplete,
            },
            carry,
        ),
        Err(e) => (
            Outcome {
                index,
                values: Vec::new(),
                failure: Some(e.to_string()),
                incomplete: None,
            },
            None,
        ),
    }
}

/// The equilibrium at `spin_hz` from `start`, else from the model's start.
fn equilibrium(
    model: &dyn Model,
    p: &[f64],
    spin_hz: f64,
    start: Option<&[f64]>,
) -> Result<Vec<f64>, SimError> {
    let opts = EquilibriumOptions::default();
    let initial = &model.info().initial_guess;
    if let Some(q) = start
        && let Ok(eq) = solve_equilibrium(model, spin_hz, p, q, &opts)
    {
        return Ok(eq.q);
    }
    solve_equilibrium(model, spin_hz, p, initial, &opts).map(|eq| eq.q)
}

/// What [`evaluate`] gives at one point.
struct Evaluated {
    values: Vec<f64>,
    incomplete: Option<String>,
    carry: Option<Carry>,
}

impl Evaluated {
    fn complete(values: Vec<f64>, carry: Option<Carry>) -> Self {
        Evaluated {
            values,
            incomplete: None,
            carry,
        }
    }
}

/// The analysis's values at the parameters `p`, with the equilibrium found
/// (if the analysis has one spin).
fn evaluate(
    model: &dyn Model,
    p: &[f64],
    analysis: &Analysis,
    carry: Option<Carry>,
) -> Result<Evaluated, SimError> {
    let info = model.info();
    let start = carry.as_ref().map(|c| c.q.as_slice());
    let keep = |q: Vec<f64>| {
        Some(Carry {
            q,
            modes: Vec::new(),
            whitening: Vec::new(),
        })
    };
    info.check_params(p)
        .map_err(|e| SimError::InvalidArgument(e.to_string()))?;
    match analysis {
        Analysis::Modes { spin_hz } => evaluate_modes(model, p, *spin_hz, carry),
        Analysis::Cmrr { spin_hz, setup } => {
            let q = equilibrium(model, p, *spin_hz, start)?;
            let values = vec![cmrr_at(model, p, setup, *spin_hz, &q)?.cmrr];
            Ok(Evaluated::complete(values, keep(q)))
        }
        Analysis::Selfcenter { spin_hz, vectors } => {
            let q = equilibrium(model, p, *spin_hz, start)?;
            let len = info.report_len();
            let (mut val, mut jac) = (vec![0.0; len], vec![0.0; len * info.n()]);
            model.report(&q, omega_of_hz(*spin_hz), p, &mut val, &mut jac);
            let values = vectors
                .iter()
                .map(|(_, o)| val[*o].hypot(val[o + 1]))
                .collect();
            Ok(Evaluated::complete(values, keep(q)))
        }
        Analysis::Instability {
            from_hz,
            to_hz,
            step_hz,
        } => evaluate_instability(model, p, (*from_hz, *to_hz), *step_hz),
    }
}

/// [`evaluate`] of [`Analysis::Modes`]: the eigenpairs continued from the
/// neighbours' in `carry`, which then holds this point's too.
fn evaluate_modes(
    model: &dyn Model,
    p: &[f64],
    spin_hz: f64,
    carry: Option<Carry>,
) -> Result<Evaluated, SimError> {
    let start = carry.as_ref().map(|c| c.q.as_slice());
    let q = equilibrium(model, p, spin_hz, start)?;
    // The eigenpairs continue from the neighbours', as a Campbell
    // sweep's do, in the metric of the block's first point.
    let (mut older, whitening) = carry.map_or_else(Default::default, |c| (c.modes, c.whitening));
    let history: Vec<&Modes> = older.iter().collect();
    let hint = (!history.is_empty()).then(|| Hint {
        history: &history,
        whitening: Some(&whitening),
    });
    let m = modes_with_hint(model, &q, spin_hz, p, &ModeOptions::default(), hint)?;
    let nu = m.modes.iter().map(|m| m.freq_hz);
    let values = nu.chain(m.modes.iter().map(|m| m.re)).collect();
    let whitening = if history.is_empty() {
        m.energy_whitening.clone()
    } else {
        whitening
    };
    // The oldest modes' buffers go back to the pool for the next
    // point's (as in a Campbell sweep).
    while older.len() >= SCAN_HISTORY {
        if let Some(old) = older.pop() {
            crate::modes::recycle(old);
        }
    }
    older.insert(0, m);
    let carry = Carry {
        q,
        modes: older,
        whitening,
    };
    Ok(Evaluated::complete(values, Some(carry)))
}

/// [`evaluate`] of [`Analysis::Instability`] over `from_hz..to_hz`.
fn evaluate_instability(
    model: &dyn Model,
    p: &[f64],
    (from_hz, to_hz): (f64, f64),
    step_hz: f64,
) -> Result<Evaluated, SimError> {
    let info = model.info();
    let opts = StabilityOptions {
        step_hz,
        parallelism: Parallelism::Serial,
        ..StabilityOptions::default()
    };
    let st = instability_regions(model, p, from_hz, to_hz, &info.initial_guess, &opts)?;
    if st.scan.is_empty() {
        return Err(st.failures.first().map_or_else(
            || SimError::InvalidArgument("no spin of the range could be computed".into()),
            |f| f.error.clone(),
        ));
    }
    // No region: the widest region's edges and the largest growth
    // are NaN (written as empty cells), the count is 0.
    let widest = st
        .regions
        .iter()
        .max_by(|a, b| (a.to_hz - a.from_hz).total_cmp(&(b.to_hz - b.from_hz)));
    let growth = st
        .regions
        .iter()
        .max_by(|a, b| a.max_growth.total_cmp(&b.max_growth));
    let values = vec![
        st.regions.len() as f64,
        widest.map_or(f64::NAN, |r| r.from_hz),
        widest.map_or(f64::NAN, |r| r.to_hz),
        growth.map_or(f64::NAN, |r| r.max_growth),
        growth.map_or(f64::NAN, |r| r.max_growth_at_hz),
    ];
    // Spins that failed leave the search incomplete: said in the
    // point's status, beside the values found.
    let incomplete = st.failures.first().map(|f| {
        format!(
            "incomplete: {} of {} spins failed (the first at {} Hz: {})",
            st.failures.len(),
            st.attempted,
            f.spin_hz,
            f.message
        )
    });
    Ok(Evaluated {
        values,
        incomplete,
        carry: None,
    })
}
