//! The uniform scan of a search: its spins and limits, and the search of
//! the gaps where points failed.

use super::search::{Sample, Search};
use crate::equilibrium::solve_equilibrium_path_with;
use crate::error::SimError;
use crate::number::Num;
use crate::sweep::{PointFailure, analyze_points, use_parallel};

/// Gaps between good scan points at most this many scan steps wide are
/// searched ([`Search::fill_gaps`]); wider ones (a whole stretch where the
/// coordinates are singular) are left as failed.
pub(super) const GAP_STEPS: usize = 8;

/// Levels of the search of a gap: `2^GAP_LEVELS − 1` spins at most.
const GAP_LEVELS: u32 = 4;

/// Scan points whose modes are held at once: whole continuation chunks
/// ([`crate::sweep::CHUNK`]), enough of them to keep every thread busy.
const SCAN_BLOCK: usize = 64 * crate::sweep::CHUNK;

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
pub(super) fn scan_spins(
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

impl Search<'_> {
    /// The uniform scan: the equilibrium path by continuation and the
    /// verdict at each good point (failed points are recorded).
    pub(super) fn scan(&mut self, spins: &[f64], start: &[f64]) -> Vec<Sample> {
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
    pub(super) fn fill_gaps(&mut self, scan: &mut Vec<Sample>, step_hz: f64) {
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
}
