//! Equilibria along a spin sweep by continuation: the predictor, sub-steps,
//! and the small-amplitude branch.

use super::step::max_abs;
use super::{Equilibrium, EquilibriumOptions, solve_equilibrium};
use crate::error::SimError;
use crate::model::Model;

/// Equilibria along a spin sweep (Hz) by continuation, with default options.
/// See [`solve_equilibrium_path_with`].
pub fn solve_equilibrium_path(
    model: &dyn Model,
    params: &[f64],
    spins_hz: &[f64],
    start: &[f64],
) -> Vec<Result<Equilibrium, SimError>> {
    solve_equilibrium_path_with(
        model,
        params,
        spins_hz,
        start,
        &EquilibriumOptions::default(),
    )
}

/// Equilibria along a spin sweep (Hz) by continuation.
///
/// Each point starts from the roots at the points just before it,
/// extrapolated by the Lagrange polynomial through the last two or three
/// (when the spacing allows, see `predict`), and, if that solve fails, from
/// the last good root (the first point from `start`). When
/// a point fails, it is retried from the last good root in 2, 4, …,
/// `2^path_halvings` equal sub-steps of spin; if that fails too, the point's
/// original error is returned and the sweep continues from the last good root.
pub fn solve_equilibrium_path_with(
    model: &dyn Model,
    params: &[f64],
    spins_hz: &[f64],
    start: &[f64],
    opts: &EquilibriumOptions,
) -> Vec<Result<Equilibrium, SimError>> {
    let mut out = Vec::with_capacity(spins_hz.len());
    let mut last: Option<(f64, Vec<f64>)> = None;
    // The roots at the (up to) three points just before, newest first,
    // for the predictor; emptied by a failure.
    let mut recent: Vec<(f64, Vec<f64>)> = Vec::with_capacity(3);
    let mut predicted = vec![0.0; start.len()];
    for &nu in spins_hz {
        let from = last.as_ref().map_or(start, |(_, q)| q.as_slice());
        let mut res = match predict(&recent, nu, &mut predicted) {
            // From the extrapolated root; from the last root if that fails.
            true => solve_equilibrium(model, nu, params, &predicted, opts)
                .or_else(|_| solve_equilibrium(model, nu, params, from, opts)),
            false => solve_equilibrium(model, nu, params, from, opts),
        };
        if let (Err(e), Some((nu_good, q_good))) = (&res, &last) {
            if !matches!(e, SimError::BadLength { .. }) {
                if let Some(eq) = substeps(model, params, *nu_good, q_good, nu, opts) {
                    res = Ok(eq);
                }
            }
        }
        if opts.prefer_small_root {
            res = prefer_small(model, params, nu, start, res, opts);
        }
        match &res {
            Ok(eq) => {
                let mut slot = if recent.len() == 3 {
                    recent.pop().expect("three roots")
                } else {
                    (nu, Vec::new())
                };
                slot.0 = nu;
                slot.1.clear();
                slot.1.extend_from_slice(&eq.q);
                recent.insert(0, slot);
                // (The last root's buffer is reused.)
                match &mut last {
                    Some((nu_last, q_last)) => {
                        *nu_last = nu;
                        q_last.clear();
                        q_last.extend_from_slice(&eq.q);
                    }
                    None => last = Some((nu, eq.q.clone())),
                }
            }
            Err(_) => recent.clear(),
        }
        out.push(res);
    }
    out
}

/// The start for the root at spin `nu` from the roots at the points just
/// before (`recent`, newest first): the Lagrange polynomial through them
/// (two or three), extrapolated one spacing ahead, into `out`. `false`
/// (no prediction) with fewer than two roots, for a step longer than twice
/// the last spacing, or when the spins are not distinct.
fn predict(recent: &[(f64, Vec<f64>)], nu: f64, out: &mut [f64]) -> bool {
    let m = recent.len().min(3);
    if m < 2 {
        return false;
    }
    let (nu0, nu1) = (recent[0].0, recent[1].0);
    let h = (nu - nu0).abs();
    if !(h > 0.0 && h <= 2.0 * (nu0 - nu1).abs()) {
        return false;
    }
    let nodes: [f64; 3] = std::array::from_fn(|k| recent[k.min(m - 1)].0);
    let Some(w) = crate::lagrange_weights(&nodes[..m], nu) else {
        return false;
    };
    for (j, x) in out.iter_mut().enumerate() {
        *x = (0..m).map(|k| w[k] * recent[k].1[j]).sum();
    }
    out.iter().all(|x| x.is_finite())
}

/// The root at `nu` continued from the root `q0` at `nu0` as one step of
/// [`solve_equilibrium_path_with`] takes it (without the predictor): from
/// `q0`, else in sub-steps from it, and, with
/// [`EquilibriumOptions::prefer_small_root`], the small root from `start`
/// where the continued one is large or missing. So a spin between two
/// points of a path is solved on the branch the path would follow.
pub(crate) fn continue_to(
    model: &dyn Model,
    params: &[f64],
    (nu0, q0): (f64, &[f64]),
    nu: f64,
    start: &[f64],
    opts: &EquilibriumOptions,
) -> Result<Equilibrium, SimError> {
    let mut res = solve_equilibrium(model, nu, params, q0, opts);
    if let Err(e) = &res {
        if !matches!(e, SimError::BadLength { .. }) {
            if let Some(eq) = substeps(model, params, nu0, q0, nu, opts) {
                res = Ok(eq);
            }
        }
    }
    if opts.prefer_small_root {
        res = prefer_small(model, params, nu, start, res, opts);
    }
    res
}

/// The smaller of the continued root and a fresh solve from `start`, when the
/// continued root is large or missing (see [`EquilibriumOptions::prefer_small_root`]).
fn prefer_small(
    model: &dyn Model,
    params: &[f64],
    nu: f64,
    start: &[f64],
    res: Result<Equilibrium, SimError>,
    opts: &EquilibriumOptions,
) -> Result<Equilibrium, SimError> {
    let scale = max_abs(start).max(opts.q_floor);
    let large = match &res {
        Ok(eq) => max_abs(&eq.q) > opts.branch_factor * scale,
        Err(SimError::BadLength { .. }) => false,
        Err(_) => true,
    };
    if !large {
        return res;
    }
    match (solve_equilibrium(model, nu, params, start, opts), res) {
        (Ok(fresh), Ok(cont)) if max_abs(&fresh.q) < max_abs(&cont.q) => Ok(fresh),
        (Ok(fresh), Err(_)) => Ok(fresh),
        (_, res) => res,
    }
}

/// Continuation from `(nu0, q0)` to `nu1` in 2, 4, … equal sub-steps.
fn substeps(
    model: &dyn Model,
    params: &[f64],
    nu0: f64,
    q0: &[f64],
    nu1: f64,
    opts: &EquilibriumOptions,
) -> Option<Equilibrium> {
    'levels: for level in 1..=opts.path_halvings {
        let m = 1usize << level;
        let mut q = q0.to_vec();
        for j in 1..=m {
            let nu = if j == m {
                nu1
            } else {
                nu0 + (nu1 - nu0) * j as f64 / m as f64
            };
            match solve_equilibrium(model, nu, params, &q, opts) {
                Ok(eq) if j == m => return Some(eq),
                Ok(eq) => q = eq.q,
                Err(_) => continue 'levels,
            }
        }
    }
    None
}
