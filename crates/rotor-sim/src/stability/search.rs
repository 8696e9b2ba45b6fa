//! One instability search: its points (each an equilibrium and its modes,
//! continued from a neighbour) and the entry point that runs it.

use faer::c64;

use super::scan::{GAP_STEPS, scan_spins};
use super::{Growth, Stability, StabilityOptions};
use crate::equilibrium::{Equilibrium, continue_to, solve_equilibrium};
use crate::error::SimError;
use crate::model::Model;
use crate::modes::{Modes, modes_at};
use crate::number::Num;
use crate::sweep::PointFailure;

/// A good point of the analysis: its verdict, equilibrium and eigenvalues.
#[derive(Debug, Clone)]
pub(super) struct Sample {
    pub(super) growth: Growth,
    pub(super) q: Vec<f64>,
    pub(super) eigenvalues: Vec<c64>,
}

impl Sample {
    pub(super) fn of(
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

    pub(super) fn spin(&self) -> f64 {
        self.growth.spin_hz
    }
}

pub(super) fn sample_at(
    model: &dyn Model,
    params: &[f64],
    spin_hz: f64,
    start: &[f64],
    opts: &StabilityOptions,
) -> Result<(Sample, Equilibrium), SimError> {
    let eq = solve_equilibrium(model, spin_hz, params, start, &opts.equilibrium)?;
    let modes = modes_at(model, &eq, params, &opts.modes)?;
    Ok((Sample::of(model, params, &modes, &eq.q, opts)?, eq))
}

/// Instability regions of a model over `[from_hz, to_hz]` (see the module
/// docs), the continuation starting at `start`. For the regions of the
/// undamped model, pass [`undamped`](super::undamped) parameters.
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
pub(super) struct Search<'a> {
    pub(super) model: &'a dyn Model,
    pub(super) params: &'a [f64],
    pub(super) opts: &'a StabilityOptions,
    /// The scan's start (the model's start, or the caller's).
    start: &'a [f64],
    /// The scanned range (Hz).
    pub(super) range: (f64, f64),
    pub(super) failures: Vec<PointFailure>,
    /// Spins the edge bisections could not solve.
    skipped: Vec<PointFailure>,
    pub(super) attempted: usize,
}

impl Search<'_> {
    /// The sample at `spin_hz`, its equilibrium continued from `from` as
    /// the scan's path would continue it (see [`continue_to`]), so that it
    /// lies on the branch of the scan's points.
    pub(super) fn sample_from(&mut self, spin_hz: f64, from: &Sample) -> Result<Sample, SimError> {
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
    pub(super) fn sample(&mut self, spin_hz: f64, from: &Sample) -> Option<Sample> {
        match self.sample_from(spin_hz, from) {
            Ok(m) => Some(m),
            Err(e) => {
                self.skipped.push(PointFailure::new(spin_hz, e));
                None
            }
        }
    }
}
